#pragma once
// Chi-square distribution for gating and consistency bounds, header-only on the incomplete
// gamma functions (core/incomplete_gamma.hpp): χ²(k) at x is P(k/2, x/2).
#include <cmath>
#include <stdexcept>

#include "uavkf/core/incomplete_gamma.hpp"

namespace uavkf {

namespace detail {
inline void check_chi_square_dof(double dof) {
  if (!(dof > 0.0) || !std::isfinite(dof))
    throw std::domain_error("chi-square: degrees of freedom must be finite and > 0");
}
}  // namespace detail

/// Quantile (inverse CDF) of the chi-square distribution with `dof` > 0 degrees of freedom,
/// for 0 < p < 1. Throws std::domain_error on arguments outside those ranges.
inline double chi_square_quantile(double p, double dof) {
  detail::check_chi_square_dof(dof);
  if (!(p > 0.0 && p < 1.0)) throw std::domain_error("chi-square quantile: p must be in (0, 1)");
  // From the smaller tail: its logarithm is exact where the other rounds to 0.
  return p <= 0.5 ? 2.0 * gamma::inverse(0.5 * dof, std::log(p), true)
                  : 2.0 * gamma::inverse(0.5 * dof, std::log1p(-p), false);
}

/// Cumulative distribution function P(X <= x) of the chi-square distribution.
inline double chi_square_cdf(double x, double dof) {
  detail::check_chi_square_dof(dof);
  if (!(x > 0.0)) return 0.0;
  return std::exp(gamma::log_lower(0.5 * dof, 0.5 * x));
}

/// Upper tail P(X > x), exact where the CDF rounds to 1 (x = 100 in one dimension: 1.5e-23).
inline double chi_square_upper_tail(double x, double dof) {
  detail::check_chi_square_dof(dof);
  if (!(x > 0.0)) return 1.0;
  return std::exp(gamma::log_upper(0.5 * dof, 0.5 * x));
}

/// The x with P(X > x) = q, for 0 < q < 1 (the quantile from the upper tail, exact for tiny q).
inline double chi_square_upper_quantile(double q, double dof) {
  detail::check_chi_square_dof(dof);
  if (!(q > 0.0 && q < 1.0)) throw std::domain_error("chi-square upper quantile: q must be in (0, 1)");
  return q <= 0.5 ? 2.0 * gamma::inverse(0.5 * dof, std::log(q), false)
                  : 2.0 * gamma::inverse(0.5 * dof, std::log1p(-q), true);
}

/// Two-sided probability interval of the average of `runs` independent chi-square(dof)
/// statistics, e.g. the ANEES bounds of Bar-Shalom, Li & Kirubarajan (2001), sec. 5.4.2.
struct ChiSquareInterval {
  double lower;
  double upper;
};
inline ChiSquareInterval average_chi_square_interval(double probability, int dof, int runs) {
  if (!(probability > 0.0 && probability < 1.0) || dof <= 0 || runs <= 0)
    throw std::domain_error("chi-square interval: need 0 < probability < 1, dof > 0, runs > 0");
  const double tail = 0.5 * (1.0 - probability);
  const double k = static_cast<double>(dof) * runs;
  return {chi_square_quantile(tail, k) / runs, chi_square_upper_quantile(tail, k) / runs};
}

/// The `probability` quantile of chi-square(m) for gates, cached for the last m: the quantile
/// is an iterative root-find, a gate sees the same measurement size update after update.
/// The probability is checked at construction (std::invalid_argument outside (0, 1)).
/// in_sigma(g): the gate of g standard deviations — γ = g² in one dimension, the same tail
/// probability in m — exact for any g (a probability near 1 would round to 1 beyond g ≈ 8).
class ChiSquareThreshold {
 public:
  explicit ChiSquareThreshold(double probability) : tail_(1.0 - probability) {
    if (!(probability > 0.0 && probability < 1.0))
      throw std::invalid_argument("chi-square threshold: probability must be in (0, 1)");
  }
  static ChiSquareThreshold in_sigma(double sigma) {
    if (!(sigma > 0.0) || !std::isfinite(sigma))
      throw std::invalid_argument("chi-square threshold: a gate in sigma must be finite and > 0");
    const double tail = chi_square_upper_tail(sigma * sigma, 1.0);
    if (!(tail > 0.0))
      throw std::invalid_argument("chi-square threshold: a gate beyond 38 sigma has no tail");
    return ChiSquareThreshold(tail, sigma);
  }
  double probability() const { return 1.0 - tail_; }
  double operator()(int m) const {
    if (m != dof_) {
      threshold_ = m == 1 && sigma_ > 0.0 ? sigma_ * sigma_ : chi_square_upper_quantile(tail_, m);
      dof_ = m;
    }
    return threshold_;
  }

 private:
  ChiSquareThreshold(double tail, double sigma) : tail_(tail), sigma_(sigma) {}
  double tail_;         ///< 1 − probability
  double sigma_ = 0.0;  ///< > 0 for a gate in σ
  mutable int dof_ = -1;
  mutable double threshold_ = 0.0;
};

}  // namespace uavkf
