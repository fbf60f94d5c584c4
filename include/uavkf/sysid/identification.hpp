#pragma once
// What every identification method returns (the Kalman filters with parameters in the state,
// recursive least squares, the batch fits): each parameter's estimate with its σ, the truth
// when the data were simulated, and the estimates over time (the convergence plot).
#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace uavkf::sysid {

struct IdentifiedParameter {
  std::string name;  ///< as printed and in the JSON, e.g. "k_T", "C_m_alpha"
  std::string unit;  ///< SI, e.g. "N/(rad/s)^2"; "" when dimensionless
  double estimate = 0.0;
  double sigma = 0.0;           ///< 1σ of the posterior (NaN when the method gives none)
  std::optional<double> truth;  ///< known for simulated data only
};

/// Scores against the truth (NaN without one): the relative error estimate/truth − 1 and the
/// normalised error (estimate − truth)/σ, N(0, 1) for a consistent estimator.
inline double relative_error(const IdentifiedParameter& p) {
  return p.truth ? p.estimate / *p.truth - 1.0 : NAN;
}
inline double normalised_error(const IdentifiedParameter& p) {
  return p.truth ? (p.estimate - *p.truth) / p.sigma : NAN;
}

/// The estimate and σ of every parameter at a time: one row of the convergence plot.
struct ConvergenceSample {
  double t_s = 0.0;
  std::vector<double> estimate, sigma;  ///< in IdentifiedParameter order
};

struct Identification {
  std::string model;   ///< "battery", "fixed_wing", "quadrotor", "thrust_stand"
  std::string method;  ///< "ekf", "ukf", "iekf", "rls", "batch", ...
  std::vector<IdentifiedParameter> parameters;
  std::vector<ConvergenceSample> history;  ///< oldest first; empty for a batch fit
  double cost_s = 0.0;                     ///< wall time of the estimation (data generation excluded)
};

}  // namespace uavkf::sysid
