#pragma once
// `uavkf identify`: system identification.
//   uavkf identify CONFIG.toml [--json] [-o DIR]   a model, its priors and the data (a simulated
//                                                  flight, so every parameter has a truth), by the
//                                                  method the config names (docs/sysid.md)
//   uavkf identify --thrust-stand FILE.csv [--json] the rotor coefficients of a thrust-stand sweep
//                                                  (sysid/thrust_stand_fit.hpp), each with its σ,
//                                                  and the same fit on the sweep's rising and
//                                                  falling halves
// Both print a table of estimates with σ (and the truth where known); --json prints
// {"parameters": {NAME: {"estimate", "sigma", "truth"}}, ...}; -o DIR also writes
// DIR/identification.json with the estimates over time (the convergence plot's data);
// --monte-carlo N flies N seeds and prints each parameter's error statistics and the coverage
// of its 95% interval; --method M runs another of the model's methods on the same config.
#include <filesystem>
#include <string>

namespace uavkf::app {

struct IdentifyOptions {
  std::filesystem::path config;
  std::filesystem::path thrust_stand;
  std::filesystem::path output_dir;
  std::string method;  ///< non-empty: instead of the config's (scenario::identification_methods)
  bool json = false;
  int monte_carlo = 0;  ///< > 0: that many flights (seeds from the scenario's), the errors' statistics
  int threads = 1;
};

/// Throws io::FormatError on a malformed file, scenario::ScenarioError on a malformed config
/// ("FILE:LINE: key: reason").
void identify_command(const IdentifyOptions& options);

}  // namespace uavkf::app
