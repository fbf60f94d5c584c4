#pragma once
// Shared checks for every filter's predict(): the time step must be finite and non-negative,
// the belief well formed, and the result finite, or the belief stays as it was.
#include <cmath>

#include "uavkf/filters/measurement_update.hpp"

namespace uavkf {

template <class Belief> bool prediction_input_is_valid(const Belief& b, double dt) {
  return std::isfinite(dt) && dt >= 0.0 && belief_is_valid(b);
}

// The KF/EKF covariance step, given the propagated mean x and the transition Jacobian F:
// P⁺ = F P Fᵀ + Q, and cov(x_k, x_k+1) = P Fᵀ into `C_prev_next` for the RTS smoother.
template <ManifoldState X, class FMat, class QMat>
Status commit_jacobian_prediction(Gaussian<X>& b, const X& x, const FMat& F, const QMat& Q,
                                  CovOf<X>* C_prev_next) {
  const CovOf<X> PFt = b.cov * F.transpose();
  CovOf<X> P = F * PFt + Q;
  symmetrize(P);
  if (!all_finite(P) || !all_finite(F) || !state_is_finite(x)) return Status::NumericalFailure;
  if (C_prev_next) *C_prev_next = PFt;
  b.mean = x;
  b.cov = P;
  return Status::Accepted;
}

}  // namespace uavkf
