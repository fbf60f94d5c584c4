#include "uavkf/eval/estimator_family.hpp"

namespace uavkf::eval {

std::string_view to_string(EstimatorFamily f) {
  switch (f) {
    case EstimatorFamily::Kf:
      return "KF";
    case EstimatorFamily::Ekf:
      return "EKF";
    case EstimatorFamily::Ukf:
      return "UKF";
    case EstimatorFamily::Robust:
      return "robust";
    case EstimatorFamily::Adaptive:
      return "adaptive";
    case EstimatorFamily::AdaptiveUkf:
      return "adaptive UKF";
    case EstimatorFamily::RobustAdaptive:
      return "robust adaptive";
    case EstimatorFamily::RobustParameters:
      return "robust (parameters)";
    case EstimatorFamily::Complementary:
      return "complementary";
    case EstimatorFamily::MultipleModel:
      return "multiple model";
    case EstimatorFamily::Smoother:
      return "smoother";
    case EstimatorFamily::Batch:
      return "batch";
    case EstimatorFamily::Truth:
      return "truth";
  }
  return "?";
}

}  // namespace uavkf::eval
