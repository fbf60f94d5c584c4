#pragma once
// The "tracking" application: the generic filters on a simulated target (constant-velocity
// truth, position or range-bearing measurements) in the cases that separate them —
// nominal, nonlinear, outliers, a wrong measurement noise, lost measurements, an
// unmodelled manoeuvre and uncertain parameters. One run is one seeded trajectory.
#include <string>
#include <vector>

#include "campaign.hpp"

namespace uavkf::app {

const std::vector<std::string>& tracking_case_names();
/// Whether `estimator` runs in `case_name` (each case has its own list).
bool tracking_case_has(const std::string& case_name, const std::string& estimator);
/// Every estimator of any case; a run dispatches on ScenarioSpec::tracking_case.
std::vector<EstimatorInfo> tracking_estimators();

}  // namespace uavkf::app
