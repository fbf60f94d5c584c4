#pragma once
// The class an estimator belongs to in the comparison tables (the survey's classes), declared
// with the estimator rather than read from its name.
#include <string_view>

namespace uavkf::eval {

enum class EstimatorFamily {
  Kf,                ///< the linear Kalman filter
  Ekf,               ///< extended (and iterated extended) Kalman filters
  Ukf,               ///< unscented (and square-root unscented) Kalman filters
  Robust,            ///< outlier-robust policies: gates, Huber, Student-t, noise scaling
  Adaptive,          ///< noise or model adaptation: Sage–Husa, covariance matching, VB, fading
  AdaptiveUkf,       ///< an adaptive UKF
  RobustAdaptive,    ///< both at once
  RobustParameters,  ///< robust to uncertain model parameters (guaranteed cost)
  Complementary,     ///< complementary attitude filters (no covariance)
  MultipleModel,     ///< banks of filters: IMM, the Gaussian-sum heading alignment
  Smoother,          ///< fixed-interval smoothers (every measurement of the run: not causal)
  Batch,             ///< batch fits over a whole record (output error): no filter, the reference
  Truth,             ///< no estimator: the true state (a controller fed the truth, the reference)
};

/// The table's word: "KF", "EKF", "UKF", "robust", "adaptive", "adaptive UKF",
/// "robust adaptive", "robust (parameters)", "complementary", "multiple model", "smoother",
/// "batch", "truth".
[[nodiscard]] std::string_view to_string(EstimatorFamily family);

/// The plain filters (KF, EKF) the robust and adaptive ones are measured against.
[[nodiscard]] constexpr bool is_plain(EstimatorFamily family) {
  return family == EstimatorFamily::Kf || family == EstimatorFamily::Ekf;
}

}  // namespace uavkf::eval
