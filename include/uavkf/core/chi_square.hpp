#pragma once
// Chi-square distribution for gating and consistency bounds. Compiled in src/ on top of
// Boost.Math so that Boost stays a private dependency of the library.
namespace uavkf {

/// Quantile (inverse CDF) of the chi-square distribution with `dof` > 0 degrees of freedom,
/// for 0 < p < 1. Throws std::domain_error on arguments outside those ranges.
double chi_square_quantile(double p, double dof);

/// Cumulative distribution function P(X <= x) of the chi-square distribution.
double chi_square_cdf(double x, double dof);

/// Upper tail P(X > x), exact where the CDF rounds to 1 (x = 100 in one dimension: 1.5e-23).
double chi_square_upper_tail(double x, double dof);

/// The x with P(X > x) = q, for 0 < q < 1 (the quantile from the upper tail, exact for tiny q).
double chi_square_upper_quantile(double q, double dof);

/// Two-sided probability interval of the average of `runs` independent chi-square(dof)
/// statistics, e.g. the ANEES bounds of Bar-Shalom, Li & Kirubarajan (2001), sec. 5.4.2.
struct ChiSquareInterval {
  double lower;
  double upper;
};
ChiSquareInterval average_chi_square_interval(double probability, int dof, int runs);

/// The `probability` quantile of chi-square(m) for gates, cached for the last m: the quantile
/// is an iterative root-find, a gate sees the same measurement size update after update.
/// The probability is checked at construction (std::invalid_argument outside (0, 1)).
/// in_sigma(g): the gate of g standard deviations — γ = g² in one dimension, the same tail
/// probability in m — exact for any g (a probability near 1 would round to 1 beyond g ≈ 8).
class ChiSquareThreshold {
 public:
  explicit ChiSquareThreshold(double probability);
  static ChiSquareThreshold in_sigma(double sigma);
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
  double tail_;          ///< 1 − probability
  double sigma_ = 0.0;   ///< > 0 for a gate in σ
  mutable int dof_ = -1;
  mutable double threshold_ = 0.0;
};

}  // namespace uavkf
