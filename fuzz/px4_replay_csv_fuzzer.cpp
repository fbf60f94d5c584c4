// PX4's EKF replay CSV set (io/px4_replay_csv.hpp) from sections "--- imu_data.csv\n...": a
// FormatError or a log, nothing else.
#include <cstdint>

#include "fuzz_input.hpp"
#include "uavkf/io/px4_replay_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto dir = uavkf::fuzz::fresh_dir();
  uavkf::fuzz::write_sections(
      uavkf::fuzz::text(data, size), dir,
      {"imu_data.csv", "baro_data.csv", "gps_data.csv", "mag_data.csv", "flow_data.csv", "rng_data.csv"});
  try {
    (void)uavkf::io::read_px4_replay_csv(dir);
  } catch (const uavkf::io::FormatError&) {
  }
  return 0;
}
