#pragma once
// Identification configs (TOML, `uavkf identify CONFIG.toml`, a suite's identification
// scenarios, Python's uavkf.identify): which model, which method, the priors and the data.
// Strict like the scenario files: an unknown key, a wrong type or a value out of range is a
// ScenarioError "FILE:LINE: key: reason". Schema: docs/sysid.md; identify/ has one config per
// model.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "uavkf/sim/fixed_wing_short_period.hpp"
#include "uavkf/sim/simulator.hpp"
#include "uavkf/sysid/battery_soc.hpp"
#include "uavkf/sysid/quadrotor_identification.hpp"
#include "uavkf/sysid/short_period_identification.hpp"

namespace uavkf::scenario {

/// model = "battery": SOC and the Thevenin parameters from a simulated flight's battery monitor.
struct BatteryIdentificationConfig {
  std::string scenario_name;     ///< the flight's scenario file, as written in the config
  sim::SimulationConfig flight;  ///< the simulated flight (its battery is the truth)
  sysid::TheveninPrior prior;    ///< cells and OCV curve from the flight's pack (known)
  sysid::BatteryEstimationOptions options;
  double soc_error_at_s = 60.0;  ///< the SOC error is reported this long after the first sample
};

/// model = "quadrotor": the vehicle's parameters from a simulated flight (its preset is the truth).
struct QuadrotorIdentificationConfig {
  std::string scenario_name;
  sim::SimulationConfig flight;
  sysid::QuadrotorKnowns knowns;  ///< from the flight's vehicle and battery, and its log's time stamps
  sysid::QuadrotorPrior prior;
  sysid::QuadrotorIdentificationNoise noise;
  sysid::QuadrotorIdentificationOptions options;
};

/// model = "fixed_wing": the short-period derivatives from simulated elevator manoeuvres.
struct FixedWingIdentificationConfig {
  sim::ShortPeriodFlightParams flight;  ///< its aircraft is the truth
  double guess_fraction = 0.7;          ///< the estimators start at this fraction of the truth
  double relative_sigma = 0.5;          ///< the filters' prior 1σ, a fraction of the guess
};

struct IdentificationConfig {
  std::string source;  ///< the config file
  std::string model;   ///< "battery" | "quadrotor" | "fixed_wing"
  std::string method;  ///< one of identification_methods(model), applied by with_method()
  BatteryIdentificationConfig battery;
  QuadrotorIdentificationConfig quadrotor;
  FixedWingIdentificationConfig fixed_wing;
  /// The seed of the configured flight (a Monte Carlo or a campaign flies others).
  std::uint64_t seed() const;
};

/// The methods a model's config may name, as spelled there.
const std::vector<std::string>& identification_methods(const std::string& model);

/// The same config with another method; throws std::invalid_argument when the model has no
/// such method.
IdentificationConfig with_method(IdentificationConfig config, const std::string& method);

IdentificationConfig load_identification_config(const std::filesystem::path& file);

/// The same from TOML text: `source` names it in messages, the flight's scenario path is
/// relative to `base_dir`.
IdentificationConfig parse_identification_config(const std::string& text, const std::string& source,
                                                 const std::filesystem::path& base_dir);

}  // namespace uavkf::scenario
