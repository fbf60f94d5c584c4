#pragma once
// Square-root UKF (Van der Merwe & Wan, "The square-root unscented Kalman filter for state and
// parameter estimation", ICASSP 2001). The belief carries the lower Cholesky factor L of P:
//   predict: L⁻ = qr([√W_i (Y_i ⊟ x⁻), √Q]ᵀ)ᵀ for i = 1..2n, then a rank-one update (or
//            downdate, when Wc_0 < 0) with √|Wc_0| (Y_0 ⊟ x⁻);
//   update:  the shared moment correction, which downdates L by the columns of K·chol(S).
// Deviation from the paper: chol(S) is taken of the moment S = Pzz + R rather than by QR of the
// measurement sigma points, so robust and adaptive policies that change R apply unchanged.
#include <Eigen/QR>

#include "uavkf/filters/prediction.hpp"
#include "uavkf/filters/unscented_transform.hpp"

namespace uavkf {

template <ProcessModel Fm, SigmaPointScheme Sigma = MerweScaledSigmaPoints>
class SrUkf : public MeasurementUpdates<SrUkf<Fm, Sigma>, SqrtGaussian<typename Fm::State>> {
 public:
  using State = typename Fm::State;
  using Belief = SqrtGaussian<State>;
  static constexpr int N = kDof<State>;

  Fm model;
  Sigma sigma;

  explicit SrUkf(Fm process_model, Sigma scheme = {}) : model(std::move(process_model)), sigma(scheme) {}

  [[nodiscard]] Status predict(Belief& b, double dt, CovOf<State>* C_prev_next = nullptr) const {
    if (!prediction_input_is_valid(b, dt)) return Status::InvalidInput;
    const int n = dof(b.mean);
    const SigmaWeights w = sigma.weights(n);
    if (!(w.wi > 0.0)) return Status::NumericalFailure;
    UnscentedPropagation<State> up;
    if (!unscented_propagate(model, b.mean, b.sqrt_cov, dt, w, up)) return Status::NumericalFailure;
    const CovOf<State> Q = model.Q(dt);
    if (!may_be_covariance(Q)) return Status::InvalidInput;
    CovOf<State> sqrt_Q(n, n);
    if (!psd_sqrt(Q, sqrt_Q)) return Status::NumericalFailure;

    constexpr int kCols = dim_sum(dim_scale(2, N), N);
    Mat<N, kCols> At(n, 3 * n);  // the compound matrix of eq. 20, before transposition
    At << std::sqrt(w.wi) * up.deviations.rightCols(2 * n), sqrt_Q;
    Eigen::HouseholderQR<Mat<kCols, N>> qr(At.transpose());
    CovOf<State> L = qr.matrixQR().topRows(n).template triangularView<Eigen::Upper>().transpose();
    for (int i = 0; i < n; ++i)
      if (L(i, i) < 0.0) L.col(i) = -L.col(i);  // QR fixes R only up to the signs of its rows
    if (!cholupdate(L, Vec<N>(std::sqrt(std::abs(w.wc0)) * up.deviations.col(0)), w.wc0 < 0.0 ? -1.0 : 1.0))
      return Status::NumericalFailure;
    if (!all_finite(L)) return Status::NumericalFailure;
    if (C_prev_next) *C_prev_next = weighted_outer(up.prior_offsets, up.deviations, w);
    b.mean = up.mean;
    b.sqrt_cov = L;
    return Status::Accepted;
  }

  template <class Hm>
  bool measurement_moments(const Belief& prior, const Hm& h, const State&,
                           MeasurementMoments<N, Hm::kDim>& out) const {
    return unscented_measurement_moments(h, prior.mean, prior.sqrt_cov, sigma.weights(dof(prior.mean)), out);
  }
  int iterations() const { return 1; }
};

}  // namespace uavkf
