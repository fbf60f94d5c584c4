#pragma once
// Consider states (the Schmidt–Kalman filter; Schmidt 1966; Simon, Optimal State Estimation,
// 2006, sec. 7.4): states whose uncertainty enters S and the cross-covariances but which the
// measurement must not move. The correction's gain-projection hook (filters/correction.hpp)
// restricts K = C S⁻¹ after the decision; the covariance then takes the Joseph expansion,
// valid for any gain, so P stays the true covariance of the (suboptimal) estimate and the
// considered block P_cc is left exactly as it was.
//
//   Consider policy{gate, KeepStates<N>{mask}};     // gated, only the masked states move
//   filter.update(belief, h, z, R, policy);
//
// A projection is any object with `void operator()(Mat<N, M>& K) const`.
#include <type_traits>

#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

/// A policy's noise, decision and learning hooks, with its gain projected by `projection`.
/// Policy may be a reference (a gate that keeps its lock-out count between updates).
template <class Policy, class Projection>
struct Consider {
  Policy policy;
  Projection projection;

  template <int M>
  requires NoiseEstimatingPolicy<std::remove_cvref_t<Policy>, M>
  void noise(Mat<M, M>& R) { policy.noise(R); }
  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>& R_eff) {
    return decide<M>(policy, in, R_eff);
  }
  template <int N, int M>
  void project_gain(Mat<N, M>& K) const {
    projection(K);
  }
  /// The outcome is the measurement-space image of the Kalman gain, not of the projected one.
  template <int M>
  requires LearningPolicy<std::remove_cvref_t<Policy>, M>
  void learn(const UpdateOutcome<M>& o) { policy.learn(o); }
};
template <class Policy, class Projection>
Consider(Policy&&, Projection) -> Consider<Policy, Projection>;

/// Zeroes the gain of every state whose mask entry is false: those are the consider states.
template <int N>
struct KeepStates {
  Eigen::Array<bool, N, 1> estimated;  ///< true: the measurement may move the state

  template <int M>
  void operator()(Mat<N, M>& K) const {
    for (Eigen::Index j = 0; j < K.rows(); ++j) {
      if (!estimated(j)) K.row(j).setZero();
    }
  }
};

}  // namespace uavkf
