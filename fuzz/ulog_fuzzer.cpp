// The ULog reader and PX4 conversion on arbitrary bytes: a FormatError or a log, nothing else.
#include <cstdint>

#include "fuzz_input.hpp"
#include "uavkf/io/error.hpp"
#include "uavkf/io/px4_log.hpp"
#include "uavkf/io/ulog.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const uavkf::io::UlogFile ulog = uavkf::io::read_ulog({data, size}, "input.ulg");
    (void)uavkf::io::px4_flight_log(ulog, "input.ulg");
  } catch (const uavkf::io::FormatError&) {
  }
  return 0;
}
