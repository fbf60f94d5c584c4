#pragma once
// Student-t outlier-robust update by variational Bayes (Piché, Särkkä & Hartikainen 2012,
// "Recursive outlier-robust filtering and smoothing for nonlinear systems using the
// multivariate Student-t distribution"; Roth, Özkan & Gustafsson 2013). The measurement noise
// is v | λ ~ N(0, R/λ), λ ~ Gamma(ν/2, ν/2), i.e. v ~ Student-t(ν, R). Mean-field VB
// alternates the Kalman update with R_eff = R / E[λ] and
//
//   E[λ] = (ν + m) / (ν + tr(R⁻¹ (r rᵀ + Pzz⁺))),
//
// r and Pzz⁺ being the posterior residual and measurement covariance of the last pass
// (filters/measurement_posterior.hpp). An outlier gets E[λ] ≪ 1 and so a small weight.
#include <cmath>

#include <Eigen/Cholesky>

#include "uavkf/filters/correction_policy.hpp"
#include "uavkf/filters/measurement_posterior.hpp"

namespace uavkf {

struct StudentTOptions {
  double dof = 4.0;         ///< ν: heavier tails when smaller; → ∞ is the Gaussian KF
  int max_iterations = 10;  ///< VB passes
  double tolerance = 1e-6;  ///< change of E[λ] that ends the iteration
};

class StudentTWeighting {
 public:
  StudentTWeighting() = default;
  explicit StudentTWeighting(StudentTOptions options) : options_(options) {}

  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>& R_eff) const {
    const int m = static_cast<int>(in.nu.size());
    Eigen::LLT<Mat<M, M>> R_llt(m);
    if (!factor_llt(in.R, R_llt)) return {};
    const auto L = R_llt.matrixL();
    const double nu = options_.dof;
    double lambda = 1.0;
    MeasurementPosterior<M> post;
    for (int it = 0; it < options_.max_iterations; ++it) {
      R_eff = in.R / lambda;
      if (!measurement_posterior<M>(in.nu, in.Pzz, R_eff, post)) return {};
      // tr(R⁻¹ (r rᵀ + Pzz⁺)) = ‖L⁻¹ r‖² + ‖L⁻¹ Pzz⁺ L⁻ᵀ‖ trace, by triangular solves.
      const double spread =
          L.solve(post.residual).squaredNorm() + L.solve(L.solve(post.Pzz).transpose()).trace();
      const double next = (nu + m) / (nu + spread);
      const double change = std::abs(next - lambda);
      lambda = next;
      if (change < options_.tolerance) break;
    }
    R_eff = in.R / lambda;
    return {.weight = lambda};
  }

  const StudentTOptions& options() const { return options_; }

 private:
  StudentTOptions options_{};
};

}  // namespace uavkf
