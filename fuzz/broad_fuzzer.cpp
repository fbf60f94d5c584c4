// A BROAD trial (HDF5) from arbitrary bytes: a FormatError or a trial, nothing else.
#include <cstdint>

#include "fuzz_input.hpp"
#include "uavkf/io/broad.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = uavkf::fuzz::fresh_dir() / "trial.hdf5";
  uavkf::fuzz::write_file(file, uavkf::fuzz::text(data, size));
  try {
    (void)uavkf::io::read_broad_trial(file);
  } catch (const uavkf::io::FormatError&) {
  }
  return 0;
}
