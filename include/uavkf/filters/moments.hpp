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
  /// Sized (for Dynamic dimensions) but not initialised.
  static MeasurementMoments sized(int n, int m) {
    MeasurementMoments mo;
    mo.z_hat.resize(m);
    mo.Pzz.resize(m, m);
    mo.C.resize(n, m);
    return mo;
  }
  bool is_finite() const { return all_finite(z_hat) && all_finite(Pzz) && all_finite(C); }
};

// The exact moments of a linear measurement z = H x (Kalman 1960): ẑ = H x, C = P Hᵀ,
// Pzz = H C. The KF's moments, and the UKF's when the model declares H: the unscented
// transform of a linear map reproduces them exactly for every sigma-point scheme (weights that
// sum to one, points symmetric about the mean), at n²m + nm² flops instead of 2n+1 model
// evaluations and two n×(2n+1) outer products.
template <class Belief, class HMat, int N, int M>
UAVKF_INLINE void linear_measurement_moments(const Belief& prior, const HMat& H,
                                             MeasurementMoments<N, M>& out) {
  out.z_hat.noalias() = H * prior.mean;
  out.C.noalias() = prior.cov * H.transpose();
  out.Pzz.noalias() = H * out.C;
}

}  // namespace uavkf
