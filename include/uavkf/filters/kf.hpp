#pragma once
// Linear Kalman filter (Kalman 1960): x⁺ = F x, P⁺ = F P Fᵀ + Q; measurement moments
// ẑ = H x, Pzz = H P Hᵀ, C = P Hᵀ, corrected by the shared moment correction.
// Written on the matrices F and H directly, so its moments are computed independently of the
// EKF's Jacobians and the UKF's sigma points, which are checked against it on linear models
// (the shared correction is checked against the Joseph form on its own).
#include "uavkf/filters/prediction.hpp"

namespace uavkf {

template <LinearProcessModel Fm>
class Kf : public MeasurementUpdates<Kf<Fm>, Gaussian<typename Fm::State>> {
 public:
  using State = typename Fm::State;
  using Belief = Gaussian<State>;
  static constexpr int N = kDof<State>;

  Fm model;

  explicit Kf(Fm process_model) : model(std::move(process_model)) {}

  /// Propagates the belief by dt. `C_prev_next`, if given, receives cov(x_k, x_k+1) = P Fᵀ
  /// for the RTS smoother.
  [[nodiscard]] Status predict(Belief& b, double dt, CovOf<State>* C_prev_next = nullptr) const {
    return linear_prediction(model, b, dt, C_prev_next);
  }

  template <class Hm>
  requires LinearMeasurementModel<Hm, State>
  bool measurement_moments(const Belief& prior, const Hm& h, const State&,
                           MeasurementMoments<N, Hm::kDim>& out) const {
    linear_measurement_moments(prior, h.H(), out);
    return true;
  }
  int iterations() const { return 1; }
};

}  // namespace uavkf
