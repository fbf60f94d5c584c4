#pragma once
// Scenario files: a simulated flight described in TOML (vehicle, trajectory, wind, sensors,
// faults, duration, seed), read with toml++. Strict: an unknown key, a value of the wrong type
// or out of range is a ScenarioError "FILE:LINE: key: reason". The schema is in
// docs/data_formats.md; scenarios/ has examples. (An internal library of the tool and the
// tests, so the installed uavkf has no TOML dependency.)
#include <filesystem>
#include <stdexcept>
#include <string>

#include "uavkf/sim/simulator.hpp"

namespace uavkf::scenario {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Scenario {
  std::string name;  ///< the file's stem
  sim::SimulationConfig config;
};

Scenario load_scenario(const std::filesystem::path& file);

/// The same from TOML text; `source` names it in messages.
Scenario parse_scenario(const std::string& text, const std::string& source);

}  // namespace uavkf::scenario
