#pragma once
// The one idea at the centre (DESIGN.md): every filter reduces a measurement to the moments
// (ẑ, Pzz, C); S = Pzz + R. Linear KF: ẑ = Hx, Pzz = HPHᵀ, C = PHᵀ. EKF: the same with the
// Jacobian at the linearisation point. UKF: weighted sigma-point moments.
#include "uavkf/core/numerics.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf {

template <int N, int M>
struct MeasurementMoments {
  Vec<M> z_hat;   ///< predicted measurement
  Mat<M, M> Pzz;  ///< covariance of the predicted measurement, without R
  Mat<N, M> C;    ///< state–measurement cross-covariance Pxz

  static MeasurementMoments zero(int n, int m) {
    return {Vec<M>::Zero(m), Mat<M, M>::Zero(m, m), Mat<N, M>::Zero(n, m)};
  }
  bool is_finite() const { return all_finite(z_hat) && all_finite(Pzz) && all_finite(C); }
};

}  // namespace uavkf
