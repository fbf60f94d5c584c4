// The flight-log CSV set (io/flight_log_csv.hpp) from sections "--- imu.csv\n...": a
// FormatError or a log, nothing else.
#include <cstdint>

#include "fuzz_input.hpp"
#include "uavkf/io/flight_log_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto dir = uavkf::fuzz::fresh_dir();
  uavkf::fuzz::write_sections(
      uavkf::fuzz::text(data, size), dir,
      {"truth.csv", "imu.csv", "gnss.csv", "baro.csv", "mag.csv", "range.csv", "flow.csv", "uwb_anchors.csv",
       "uwb.csv", "battery.csv", "motors.csv", "imu_1.csv", "source.txt"});
  try {
    (void)uavkf::io::read_flight_log(dir);
  } catch (const uavkf::io::FormatError&) {
  }
  return 0;
}
