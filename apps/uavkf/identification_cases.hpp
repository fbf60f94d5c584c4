#pragma once
// The "identification" application: an identification config (identify/*.toml, the model,
// its priors and the simulated flight) identified by each method the model has, on the flight
// flown again for every seed (scenario/identification_run.hpp). Scored per run over the
// model's parameters against the simulation's truth:
//   RMSE         the RMS of the parameters' relative errors, in percent;
//   NEES         the mean of the normalised squared errors ((estimate − truth)/σ)², per
//                parameter (dof 1: 1 for a consistent method);
//   in 95%       the share of parameters whose 95% interval (±1.96σ) holds the truth;
//   ns/step      the estimation's wall time per sample of the record;
//   extra        each parameter's relative error ("<name> error (%)") and the battery's SOC
//                error at the config's time ("SOC error (%)").
// The trace (first seed) is the convergence: each parameter's estimate and σ against time,
// its truth, and the NEES per history row.
#include <string>
#include <vector>

#include "campaign.hpp"

namespace uavkf::app {

std::vector<EstimatorInfo> identification_estimators();

/// The config's method an estimator of this application is ("EKF" → "ekf", ...).
const std::string& identification_method(const std::string& estimator);

}  // namespace uavkf::app
