#pragma once
// Variational-Bayes adaptive Kalman filter for an unknown, slowly varying diagonal R
// (Särkkä & Nummenmaa 2009, IEEE TAC 54(3)). Each noise variance σᵢ² carries an
// inverse-Gamma(αᵢ, βᵢ) belief. Per update, the dynamics forget (eq. 13): α⁻ = ρ α, β⁻ = ρ β;
// then the VB fixed point alternates (eqs. 16–17)
//
//   R_eff = diag(β / α),  α = α⁻ + ½,  β = β⁻ + ½ (rᵢ² + Pzz⁺ᵢᵢ),
//
// with the posterior residual r and measurement covariance Pzz⁺ of the Kalman update under
// R_eff (filters/measurement_posterior.hpp): one set of moments per update for any filter.
// Off-diagonal terms of the nominal R are ignored; the nominal diagonal is the prior mean.
#include <Eigen/Core>

#include "uavkf/filters/correction_policy.hpp"
#include "uavkf/filters/measurement_posterior.hpp"

namespace uavkf {

struct VbNoiseOptions {
  double forgetting = 0.98;     ///< ρ in (0, 1]: an exponential memory of about 1/(1 − ρ) updates
  double prior_strength = 1.0;  ///< α₀: the nominal R counts as 2α₀ samples
  int iterations = 5;           ///< VB passes per update
};

template <int M>
class VbAdaptiveNoise {
 public:
  VbAdaptiveNoise() = default;
  explicit VbAdaptiveNoise(VbNoiseOptions options) : options_(options) {}

  void noise(Mat<M, M>& R) {
    if (!started_ || alpha_.size() != R.rows()) {
      alpha_ = Vec<M>::Constant(R.rows(), options_.prior_strength);
      beta_ = alpha_.cwiseProduct(R.diagonal());
      started_ = true;
    }
    R = (beta_.cwiseQuotient(alpha_)).asDiagonal();
  }

  Decision operator()(const Innovation<M>& in, Mat<M, M>& R_eff) const {
    const double rho = options_.forgetting;
    const Vec<M> alpha = rho * alpha_.array() + 0.5;
    MeasurementPosterior<M> post;
    for (int it = 0; it < options_.iterations; ++it) {
      if (!measurement_posterior<M>(in.nu, in.Pzz, R_eff, post)) return {};
      const Vec<M> beta =
          rho * beta_.array() + 0.5 * (post.residual.array().square() + post.Pzz.diagonal().array());
      R_eff = beta.cwiseQuotient(alpha).asDiagonal();
    }
    return {};
  }

  void learn(const UpdateOutcome<M>& o) {
    const double rho = options_.forgetting;
    alpha_ = rho * alpha_.array() + 0.5;
    beta_ = rho * beta_.array() + 0.5 * (o.residual.array().square() + o.Pzz_post.diagonal().array());
  }

  /// diag(β / α), the current noise estimate.
  Mat<M, M> estimate() const { return beta_.cwiseQuotient(alpha_).asDiagonal(); }
  const VbNoiseOptions& options() const { return options_; }

 private:
  VbNoiseOptions options_{};
  Vec<M> alpha_ = zero_matrix<M, 1>();
  Vec<M> beta_ = zero_matrix<M, 1>();
  bool started_ = false;
};

}  // namespace uavkf
