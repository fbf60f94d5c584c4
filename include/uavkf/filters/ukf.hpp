#pragma once
// Unscented Kalman filter (Julier & Uhlmann 1997; Wan & Van der Merwe 2000) on manifolds:
// sigma points in the tangent space, means by the manifold fixed point, measurement residuals
// through the model's residual (angle wrapping). The correction is the shared moment one.
// A model that declares itself linear (F(dt) for the process, H() for a measurement) is
// propagated by its matrices: the unscented transform of a linear map is exact, so the result
// is the same in exact arithmetic (checked against the sigma points in
// test_filter_equivalence.cpp) at a fraction of the cost, and a singular covariance, which
// has no Cholesky factor to draw points from, is propagated too; a nonlinear process with a
// linear measurement (a GNSS position) takes sigma points for the one and matrices for the
// other.
#include "uavkf/filters/prediction.hpp"
#include "uavkf/filters/unscented_transform.hpp"

namespace uavkf {

template <ProcessModel Fm, SigmaPointScheme Sigma = MerweScaledSigmaPoints>
class Ukf : public MeasurementUpdates<Ukf<Fm, Sigma>, Gaussian<typename Fm::State>> {
 public:
  using State = typename Fm::State;
  using Belief = Gaussian<State>;
  static constexpr int N = kDof<State>;

  Fm model;
  Sigma sigma;

  explicit Ukf(Fm process_model, Sigma scheme = {}) : model(std::move(process_model)), sigma(scheme) {}

  /// `C_prev_next` receives the sigma-point cross-covariance Σ Wc (X_j ⊟ x)(Y_j ⊟ x⁺)ᵀ,
  /// the quantity the unscented RTS smoother needs (Särkkä 2008, eq. 12).
  [[nodiscard]] Status predict(Belief& b, double dt, CovOf<State>* C_prev_next = nullptr) const {
    if constexpr (LinearProcessModel<Fm>) {
      return linear_prediction(model, b, dt, C_prev_next);
    } else {
      return sigma_point_prediction(b, dt, C_prev_next);
    }
  }

  template <class Hm>
  bool measurement_moments(const Belief& prior, const Hm& h, const State&,
                           MeasurementMoments<N, Hm::kDim>& out) const {
    if constexpr (LinearMeasurementModel<Hm, State>) {
      linear_measurement_moments(prior, h.H(), out);
      return true;
    } else {
      CovOf<State> L;
      if (!cholesky_lower(prior.cov, L)) return false;
      return unscented_measurement_moments(h, prior.mean, L, sigma.weights(dof(prior.mean)), out);
    }
  }
  int iterations() const { return 1; }

 private:
  Status sigma_point_prediction(Belief& b, double dt, CovOf<State>* C_prev_next) const {
    if (!prediction_input_is_valid(b, dt)) return Status::InvalidInput;
    CovOf<State> L;
    if (!cholesky_lower(b.cov, L)) return Status::NumericalFailure;
    const SigmaWeights w = sigma.weights(dof(b.mean));
    UnscentedPropagation<State> up;
    if (!unscented_propagate(model, b.mean, L, dt, w, up)) return Status::NumericalFailure;
    // Q(dt) after the points: a model may size it from the state it propagated (Python's).
    const CovOf<State> Q = model.Q(dt);
    if (!may_be_covariance(Q)) return Status::InvalidInput;
    CovOf<State> P = weighted_outer(up.deviations, up.deviations, w) + Q;
    symmetrize(P);
    if (!all_finite(P)) return Status::NumericalFailure;
    if (C_prev_next) *C_prev_next = weighted_outer(up.prior_offsets, up.deviations, w);
    b.mean = up.mean;
    b.cov = P;
    return Status::Accepted;
  }
};

}  // namespace uavkf
