#pragma once
// The built-in Monte Carlo cases of `uavkf demo`.
#include <cstdint>
#include <vector>

#include "results.hpp"

namespace uavkf::app {

struct DemoOptions {
  int runs = 100;          ///< Monte Carlo runs per case
  std::uint64_t seed = 1;  ///< seed of the simulation, never the clock
};

/// Runs every case: "constant-velocity tracking" (linear: KF, EKF, UKF, SR-UKF) and
/// "range-bearing tracking" (nonlinear: EKF, IEKF, UKF, SR-UKF).
std::vector<CaseResult> run_demo(const DemoOptions& options);

}  // namespace uavkf::app
