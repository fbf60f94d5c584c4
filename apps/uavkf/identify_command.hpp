#pragma once
// `uavkf identify --thrust-stand FILE.csv [--json]`: the rotor coefficients of a thrust-stand
// sweep (sysid/thrust_stand_fit.hpp), each with its σ, and the same fit on the sweep's rising
// and falling halves (two sweeps of one vehicle: how far apart they come out).
#include <filesystem>

namespace uavkf::app {

struct IdentifyOptions {
  std::filesystem::path thrust_stand;
  bool json = false;
};

/// Throws io::FormatError on a malformed file.
void identify_command(const IdentifyOptions& options);

}  // namespace uavkf::app
