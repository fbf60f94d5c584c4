#pragma once
// Shared checks for every filter's predict(): the time step must be finite and non-negative,
// the belief well formed, the process noise a possible covariance (may_be_covariance), and
// the result finite, or the belief stays as it was.
#include <cmath>
#include <concepts>

#include "uavkf/filters/measurement_update.hpp"

namespace uavkf {

template <class Belief>
UAVKF_INLINE bool prediction_input_is_valid(const Belief& b, double dt) {
  return std::isfinite(dt) && dt >= 0.0 && belief_is_valid(b);
}

/// The number of leading rows of a process model's transition Jacobian that differ from the
/// identity's. A model whose trailing states only random-walk (IMU biases: F = [F_d; 0 I])
/// declares `static constexpr int kDynamicDof = D;` and the covariance step multiplies by
/// the D×N block F_d alone; every other model has all N rows dense.
template <class Fm>
constexpr int dynamic_dof() {
  if constexpr (requires {
                  { Fm::kDynamicDof } -> std::convertible_to<int>;
                }) {
    static_assert(kDof<typename Fm::State> != Dynamic && Fm::kDynamicDof > 0 &&
                      Fm::kDynamicDof <= kDof<typename Fm::State>,
                  "kDynamicDof needs a fixed-size state and 0 < kDynamicDof <= N");
    return Fm::kDynamicDof;
  } else {
    return kDof<typename Fm::State>;
  }
}

// P⁺ = F P Fᵀ and P Fᵀ for F = [F_d; 0 I] (rows D.. of F are the identity's), P symmetric.
// With B = P F_dᵀ (N×D, B_b its last N−D rows = P_b: F_dᵀ):
//   P Fᵀ = [B | P_:b],   F P Fᵀ = [[F_d B, B_bᵀ], [B_b, P_bb]],
// the same sums as the dense product without the terms of F's zero entries, in ~(D/N)·(1 + D/N)/2
// of its flops (INS: 9 of 16 rows, ~45%).
template <int D, class Cov, class FMat>
UAVKF_INLINE void propagate_covariance(const Cov& P, const FMat& F, Cov& P_next, Cov& PFt) {
  constexpr int N = Cov::RowsAtCompileTime, Nb = N - D;
  // A model that declares kDynamicDof wrongly would be silently wrong: checked with Eigen's
  // assertions on (the test build).
  eigen_assert((F.template bottomRows<Nb>() == Mat<N, N>::Identity().template bottomRows<Nb>()) &&
               "kDynamicDof: F's rows from D on must be the identity's");
  // F_dᵀ stored column-major: both products then run down contiguous columns (packets).
  const Mat<N, D> F_dt = F.template topRows<D>().transpose();
  PFt.template leftCols<D>().noalias() = P.lazyProduct(F_dt);
  PFt.template rightCols<Nb>() = P.template rightCols<Nb>();
  const auto B = PFt.template leftCols<D>();
  P_next.template topLeftCorner<D, D>().noalias() = F_dt.transpose().lazyProduct(B);
  P_next.template bottomLeftCorner<Nb, D>() = B.template bottomRows<Nb>();
  P_next.template topRightCorner<D, Nb>() = B.template bottomRows<Nb>().transpose();
  P_next.template bottomRightCorner<Nb, Nb>() = P.template bottomRightCorner<Nb, Nb>();
}

// The KF/EKF covariance step, given the propagated mean x and the transition Jacobian F:
// P⁺ = F P Fᵀ + Q, and cov(x_k, x_k+1) = P Fᵀ into `C_prev_next` for the RTS smoother.
// kDynamicRows < N: F's rows from there on are the identity's (see dynamic_dof()).
template <int kDynamicRows = Dynamic, ManifoldState X, class FMat, class QMat>
[[nodiscard]] UAVKF_INLINE Status commit_jacobian_prediction(Gaussian<X>& b, const X& x, const FMat& F,
                                                             const QMat& Q, CovOf<X>* C_prev_next) {
  if (!may_be_covariance(Q)) return Status::InvalidInput;  // the model's Q(dt): a negative variance
  CovOf<X> P, PFt;
  if constexpr (kDynamicRows != Dynamic && kDynamicRows < kDof<X>) {
    propagate_covariance<kDynamicRows>(b.cov, F, P, PFt);
  } else {
    PFt.noalias() = b.cov * F.transpose();
    P.noalias() = F * PFt;
  }
  P += Q;
  symmetrize(P);
  // A NaN or infinity in F reaches P (Inf·0 is NaN too), so F needs no check of its own.
  if (!all_finite(P) || !state_is_finite(x)) return Status::NumericalFailure;
  if (C_prev_next) *C_prev_next = PFt;
  b.mean = x;
  b.cov = P;
  return Status::Accepted;
}

// The prediction of a linear process model x⁺ = F x (the KF's, and the UKF's when the model
// declares F: the unscented transform of a linear map is exactly F P Fᵀ, and its sigma-point
// cross-covariance exactly P Fᵀ).
template <LinearProcessModel Fm>
[[nodiscard]] UAVKF_INLINE Status linear_prediction(const Fm& model, Gaussian<typename Fm::State>& b,
                                                    double dt, CovOf<typename Fm::State>* C_prev_next) {
  using X = typename Fm::State;
  if (!prediction_input_is_valid(b, dt)) return Status::InvalidInput;
  decltype(auto) F = model.F(dt);  // a reference when the model stores F
  return commit_jacobian_prediction(b, X(F * b.mean), F, model.Q(dt), C_prev_next);
}

}  // namespace uavkf
