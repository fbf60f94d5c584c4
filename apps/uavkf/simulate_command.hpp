#pragma once
// `uavkf simulate SCENARIO.toml -o DIR`: fly a scenario, write the flight log, summarise it;
// a closed-loop scenario ([control]) also writes DIR/control.csv and its tracking figures.
#include <filesystem>

namespace uavkf::app {

struct SimulateOptions {
  std::filesystem::path scenario;
  std::filesystem::path output = "flight";
  bool progress = true;  ///< a progress bar on stderr
};

/// Throws scenario::ScenarioError / io::FormatError / std::invalid_argument on bad input.
void simulate_command(const SimulateOptions& options);

}  // namespace uavkf::app
