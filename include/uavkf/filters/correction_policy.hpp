#pragma once
// Correction policies decide what to do with an innovation. They see only the measurement
// moments, so every policy works with every filter (KF, EKF, UKF, SR-UKF) without a copy per
// filter. A policy is an object with up to four hooks, each optional:
//
//   void noise(Mat<M, M>& R)                   before the update: replace the nominal R by an
//                                              estimate (adaptive filters)
//   Decision operator()(const Innovation<M>&,  decide: accept, reject, or re-weight by writing
//                       Mat<M, M>& R_eff)      an inflated R_eff (robust filters)
//   void project_gain(Mat<N, M>& K)            restrict the gain K = C S⁻¹ (consider states,
//                                              filters/consider_states.hpp)
//   void learn(const UpdateOutcome<M>&)        after the update was committed: adapt
//
// A policy is passed by reference and keeps its state between updates, so use one policy
// object per measurement stream. Policies compose (filters/adaptive/robust_adaptive.hpp).
#include <concepts>
#include <limits>

#include "uavkf/core/types.hpp"

namespace uavkf {

template <int M>
struct Innovation {
  const Vec<M>& nu;      ///< z ⊟ ẑ
  const Mat<M, M>& Pzz;  ///< predicted measurement covariance (without R)
  const Mat<M, M>& R;    ///< measurement noise of this update (nominal, or the noise() estimate)
  double nis;            ///< νᵀ (Pzz + R)⁻¹ ν
  int iteration;         ///< 0 on the first linearisation
};

struct Decision {
  bool accept = true;
  double weight = 1.0;  ///< summary of the applied weight, for the report
  /// NIS over the gate threshold (1 = on the gate); NaN when the policy has no gate.
  double test_ratio = std::numeric_limits<double>::quiet_NaN();
};

/// What an update did, in measurement space, for learn(): with S = Pzz + R_used and the
/// update linearised as x⁺ = x + K ν, the posterior residual is z − ẑ⁺ = R_used S⁻¹ ν and the
/// posterior measurement covariance is Pzz − Pzz S⁻¹ Pzz (the measurement-space images of the
/// Kalman mean and covariance updates, valid for the UKF's statistical linearisation too).
template <int M>
struct UpdateOutcome {
  const Vec<M>& nu;           ///< prior innovation
  const Mat<M, M>& Pzz;       ///< prior measurement covariance
  const Mat<M, M>& R_used;    ///< R_eff the correction used
  const Vec<M>& residual;     ///< posterior residual R_used S⁻¹ ν
  const Mat<M, M>& Pzz_post;  ///< posterior measurement covariance
  double nis;                 ///< prior NIS with the noise() estimate
};

template <class P, int M>
concept NoiseEstimatingPolicy = requires(P& p, Mat<M, M>& R) {
  p.noise(R);
};

template <class P, int M>
concept LearningPolicy = requires(P& p, const UpdateOutcome<M>& o) {
  p.learn(o);
};

template <class P, int M>
concept DecidingPolicy = requires(P& p, const Innovation<M>& in, Mat<M, M>& R_eff) {
  { p(in, R_eff) } -> std::convertible_to<Decision>;
};

template <class P, int N, int M>
concept GainProjectingPolicy = requires(P& p, Mat<N, M>& K) {
  p.project_gain(K);
};

/// A decision that keeps no state between updates (a const call): such a policy may be
/// shared, e.g. by the modes of an IMM.
template <class P, int M>
concept StatelessPolicy = !NoiseEstimatingPolicy<P, M> && !LearningPolicy<P, M> &&
                          requires(const P& p, const Innovation<M>& in, Mat<M, M>& R_eff) {
  p(in, R_eff);
};

/// The policy's decision, or accept-as-is for a policy without one (a pure noise estimator).
template <int M, class P>
Decision decide(P& policy, const Innovation<M>& in, Mat<M, M>& R_eff) {
  if constexpr (DecidingPolicy<P, M>) {
    return policy(in, R_eff);
  } else {
    return {};
  }
}

/// The textbook correction: fuse every measurement with its nominal R.
struct Standard {
  template <int M>
  Decision operator()(const Innovation<M>&, Mat<M, M>&) const {
    return {};
  }
};

}  // namespace uavkf
