#pragma once
// Extended Kalman filter, error-state on manifolds: the covariance lives in the tangent space,
// Jacobians are ∂(f(x ⊞ δ) ⊟ f(x))/∂δ (analytic, automatic or numeric; see core/model.hpp).
// Optional iterated update (IEKF, Bell & Cathey 1993): relinearise h at the latest posterior
// mean x_i, with ẑ_i = h(x_i) + H_i (x̄ ⊟ x_i), until the step is below 1e-10.
// On a non-Euclidean state H_i is taken in x_i's tangent and used with P in x̄'s; the
// tangent-space transport (≈ Jr(x_i ⊟ x̄)) and the error-state covariance reset after x ⊞ δ are
// neglected, a first-order approximation exact for vector states.
#include "uavkf/filters/prediction.hpp"

namespace uavkf {

struct EkfOptions {
  int iterations = 1;  ///< measurement linearisations per update; > 1 gives the iterated EKF
};

template <ProcessModel Fm>
class Ekf : public MeasurementUpdates<Ekf<Fm>, Gaussian<typename Fm::State>> {
 public:
  using State = typename Fm::State;
  using Belief = Gaussian<State>;
  static constexpr int N = kDof<State>;

  Fm model;
  EkfOptions options;

  explicit Ekf(Fm process_model, EkfOptions opts = {}) : model(std::move(process_model)), options(opts) {}

  [[nodiscard]] Status predict(Belief& b, double dt, CovOf<State>* C_prev_next = nullptr) const {
    if (!prediction_input_is_valid(b, dt)) return Status::InvalidInput;
    const int n = dof(b.mean);
    CovOf<State> F(n, n);
    const State x = propagate_with_jacobian(model, b.mean, dt, F);
    return commit_jacobian_prediction<dynamic_dof<Fm>()>(b, x, F, model.Q(dt), C_prev_next);
  }

  template <class Hm>
  bool measurement_moments(const Belief& prior, const Hm& h, const State& point,
                           MeasurementMoments<N, Hm::kDim>& out) const {
    MeasJac<Hm, State> H(out.z_hat.size(), dof(point));
    out.z_hat = measure_with_jacobian(h, point, H);
    out.z_hat += H * boxminus(prior.mean, point);  // zero unless iterating
    // Small fixed sizes: coefficient-wise products (Eigen's GEMM path costs more to set up
    // than a 16×16 by 16×3 product takes).
    if constexpr (N != Dynamic && Hm::kDim != Dynamic && N <= 32) {
      out.C.noalias() = prior.cov.lazyProduct(H.transpose());
      out.Pzz.noalias() = H.lazyProduct(out.C);
    } else {
      out.C = prior.cov * H.transpose();
      out.Pzz = H * out.C;
    }
    return all_finite(H);
  }
  int iterations() const { return options.iterations < 1 ? 1 : options.iterations; }
};

}  // namespace uavkf
