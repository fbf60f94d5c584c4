#pragma once
// The regularised incomplete gamma functions P(a, x) and Q(a, x) = 1 − P(a, x) in logarithms,
// and their inverses: what the chi-square gates and consistency bounds need, header-only so
// that uavkf::core depends on Eigen alone (Boost.Math does this too, as a dependency the core
// must not have; the tests check these against it).
//
// Series and continued fraction of Numerical Recipes (Press et al., 3rd ed., sec. 6.2): the
// series for x < a + 1, the Lentz continued fraction for Q beyond, each accurate to a few ulp
// where it is used; in logarithms so that tails of 1e-300 stay representable. The inverse
// solves log P = log p (or log Q = log q) by Newton's method on the logarithm, kept inside a
// bracket that bisection shrinks whenever a step would leave it.
#include <cmath>
#include <limits>
#include <stdexcept>

namespace uavkf::gamma {

namespace detail {
inline constexpr int kMaxTerms = 100000;  // the series needs ~10√a terms near x = a
inline constexpr double kEps = 1e-16;

// log of the prefactor x^a e^-x / Γ(a). For large a its terms cancel (a log x − x against
// lgamma(a), both ~a log a): with Stirling's series lgamma(a) = (a − ½) log a − a + ½ log 2π
// + c(a) it is a (log(x/a) − d) + ½ log(a / 2π) − c(a), d = (x − a)/a, free of the cancellation.
inline double log_prefactor(double a, double x) {
  if (a < 30.0) return a * std::log(x) - x - std::lgamma(a);  // Stirling's series to 1e-16 beyond
  const double d = (x - a) / a, r = 1.0 / (a * a);
  const double log_ratio =
      std::abs(d) < 0.5 ? std::log1p(d) : std::log(x / a);  // log(x/a), exact either side
  const double stirling = (1.0 / 12.0 - r * (1.0 / 360.0 - r * (1.0 / 1260.0 - r / 1680.0))) / a;
  return a * (log_ratio - d) + 0.5 * std::log(a / (2.0 * 3.14159265358979323846)) - stirling;
}

// log P(a, x) by its series, x < a + 1: P = x^a e^-x / Γ(a+1) · Σ x^n / ((a+1)…(a+n)).
inline double log_p_series(double a, double x) {
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < kMaxTerms; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::abs(term) < std::abs(sum) * kEps) break;
  }
  return log_prefactor(a, x) + std::log(sum);
}

// log Q(a, x) by the continued fraction (modified Lentz), x ≥ a + 1.
inline double log_q_fraction(double a, double x) {
  constexpr double tiny = std::numeric_limits<double>::min() / kEps;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < kMaxTerms; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEps) break;
  }
  return log_prefactor(a, x) + std::log(h);
}
}  // namespace detail

/// log P(a, x) for a > 0, x ≥ 0 (−∞ at x = 0).
inline double log_lower(double a, double x) {
  if (!(x > 0.0)) return -std::numeric_limits<double>::infinity();
  if (x < a + 1.0) return detail::log_p_series(a, x);
  return std::log1p(-std::exp(detail::log_q_fraction(a, x)));
}

/// log Q(a, x) for a > 0, x ≥ 0 (0 at x = 0).
inline double log_upper(double a, double x) {
  if (!(x > 0.0)) return 0.0;
  if (x < a + 1.0) return std::log1p(-std::exp(detail::log_p_series(a, x)));
  return detail::log_q_fraction(a, x);
}

/// The x with log P(a, x) = log_p (lower = true) or log Q(a, x) = log_p (lower = false),
/// for log_p < 0.
inline double inverse(double a, double log_p, bool lower) {
  // Wilson–Hilferty start: x/a ≈ (1 − 1/(9a) + z/(3√a))³ with z the normal quantile, from
  // a rough inverse of the normal tail (enough: Newton refines it).
  const double p = std::exp(log_p);
  const double t = std::sqrt(-2.0 * (p < 0.5 ? log_p : std::log1p(-p)));
  double z = t - (2.515517 + 0.802853 * t + 0.010328 * t * t) /
                     (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t);
  if ((p < 0.5) == lower) z = -z;
  const double w = 1.0 - 1.0 / (9.0 * a) + z / (3.0 * std::sqrt(a));
  // Far in the lower tail, P ≈ x^a / Γ(a + 1).
  const double log_lower_p = lower ? log_p : std::log1p(-p);
  double x = w > 0.0 ? a * w * w * w : std::exp((log_lower_p + std::lgamma(a + 1.0)) / a);
  if (!(x > 0.0)) return 0.0;  // below the smallest double

  // f(x) = log F(x) − log p is monotone (increasing for P, decreasing for Q): bracket it.
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 200; ++it) {
    const double log_f = lower ? log_lower(a, x) : log_upper(a, x);
    const double f = log_f - log_p;
    if (f == 0.0) return x;
    const bool below = lower ? f < 0.0 : f > 0.0;  // the root lies above x
    (below ? lo : hi) = x;
    // d log F / dx = ± pdf / F, pdf = x^(a−1) e^−x / Γ(a).
    const double dlog = (lower ? 1.0 : -1.0) * std::exp(detail::log_prefactor(a, x) - std::log(x) - log_f);
    double next = x - f / dlog;
    if (!(next > lo && next < hi) || !std::isfinite(next))
      next = std::isfinite(hi) ? 0.5 * (lo + hi) : 2.0 * x + 1.0;
    if (std::abs(next - x) <= 4.0 * std::numeric_limits<double>::epsilon() * x) return next;
    x = next;
  }
  return x;
}

}  // namespace uavkf::gamma
