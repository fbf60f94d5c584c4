#pragma once
// Huber M-estimation update (Huber 1964; as a Kalman update: Karlgaard & Schaub 2007,
// Chang, Hu & Chang 2014). The posterior mean minimises
//
//   ½ ‖x − x̄‖²_P⁻¹ + Σᵢ ρ_k(eᵢ),   e = L⁻¹ (z − h(x)),  R = L Lᵀ,
//
// with ρ_k quadratic for |e| ≤ k and linear beyond. Iteratively re-weighted least squares:
// each pass weights the whitened posterior residuals by wᵢ = min(1, k / |eᵢ|) and re-solves
// with R_eff = L W⁻¹ Lᵀ; the residual of a trial R_eff comes from the moments
// (filters/measurement_posterior.hpp), so the filter's moments are computed once. The
// covariance is then corrected with R_eff, the usual Huber-KF choice. Only the measurement
// residuals are robustified; Karlgaard & Schaub's regression form also re-weights the prior
// block (robust to prediction outliers too), which needs the state-space regression and is
// not a policy on the measurement moments.
#include <Eigen/Cholesky>

#include "uavkf/filters/correction_policy.hpp"
#include "uavkf/filters/measurement_posterior.hpp"

namespace uavkf {

struct HuberOptions {
  double threshold = 1.345;  ///< k in σ of the whitened residual; 95% efficiency at the Gaussian
  int max_iterations = 10;   ///< IRLS passes
  double tolerance = 1e-6;   ///< largest weight change that ends the iteration
};

class HuberWeighting {
 public:
  HuberWeighting() = default;
  explicit HuberWeighting(HuberOptions options) : options_(options) {}

  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>& R_eff) const {
    const int m = static_cast<int>(in.nu.size());
    Eigen::LLT<Mat<M, M>> R_llt(m);
    if (!factor_llt(in.R, R_llt)) return {};  // cannot whiten: keep the nominal update
    const Mat<M, M> L = R_llt.matrixL();
    Vec<M> w = Vec<M>::Ones(m);
    MeasurementPosterior<M> post;
    for (int it = 0; it < options_.max_iterations; ++it) {
      R_eff = L * w.cwiseInverse().asDiagonal() * L.transpose();
      if (!measurement_posterior<M>(in.nu, in.Pzz, R_eff, post)) return {};
      const Vec<M> e = L.template triangularView<Eigen::Lower>().solve(post.residual);
      const Vec<M> w_next = (options_.threshold / e.array().abs().max(1e-300)).min(1.0).matrix();
      const double change = (w_next - w).cwiseAbs().maxCoeff();
      w = w_next;
      if (change < options_.tolerance) break;
    }
    R_eff = L * w.cwiseInverse().asDiagonal() * L.transpose();
    return {.weight = w.minCoeff()};
  }

  const HuberOptions& options() const { return options_; }

 private:
  HuberOptions options_{};
};

}  // namespace uavkf
