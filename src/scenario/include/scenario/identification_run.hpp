#pragma once
// One identification of an identification config (scenario/identification_config.hpp) on the
// flight simulated with a seed: the estimates with their truths (the simulation's), the
// samples used, and the model's own figures. What `uavkf identify`, its Monte Carlo, the
// campaign's identification application and Python's uavkf.identify all run.
#include <cstdint>
#include <map>
#include <string>

#include "scenario/identification_config.hpp"
#include "uavkf/sysid/identification.hpp"

namespace uavkf::scenario {

struct IdentificationRun {
  sysid::Identification id;  ///< every parameter with its truth
  std::size_t samples = 0;   ///< the samples the estimator was given
  std::size_t skipped = 0;   ///< of which it could not use
  /// The model's own figures: "soc_error" with "soc_error_at_s" (battery: the SOC's error that
  /// long after the first sample, the survey's [20] criterion; absent when the flight is
  /// shorter), "tracking_error_max_m" (quadrotor: how far the flight left its reference).
  std::map<std::string, double> figures;
};

/// Throws std::runtime_error when the flight is not one the model fits (a quadrotor that
/// leaves its reference by more than 5 m: the controller could not fly the excitation) and
/// whatever the estimator throws (std::invalid_argument, std::runtime_error).
IdentificationRun run_identification(const IdentificationConfig& config, std::uint64_t seed);

}  // namespace uavkf::scenario
