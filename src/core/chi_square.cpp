#include "uavkf/core/chi_square.hpp"

#include <cmath>
#include <stdexcept>

#include <boost/math/distributions/chi_squared.hpp>

namespace uavkf {

namespace {
void check_dof(double dof) {
  if (!(dof > 0.0)) throw std::domain_error("chi-square: degrees of freedom must be > 0");
}
}  // namespace

double chi_square_quantile(double p, double dof) {
  check_dof(dof);
  if (!(p > 0.0 && p < 1.0)) throw std::domain_error("chi-square quantile: p must be in (0, 1)");
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(dof), p);
}

double chi_square_cdf(double x, double dof) {
  check_dof(dof);
  if (!(x > 0.0)) return 0.0;
  return boost::math::cdf(boost::math::chi_squared_distribution<double>(dof), x);
}

double chi_square_upper_tail(double x, double dof) {
  check_dof(dof);
  if (!(x > 0.0)) return 1.0;
  return boost::math::cdf(boost::math::complement(boost::math::chi_squared_distribution<double>(dof), x));
}

double chi_square_upper_quantile(double q, double dof) {
  check_dof(dof);
  if (!(q > 0.0 && q < 1.0)) throw std::domain_error("chi-square upper quantile: q must be in (0, 1)");
  return boost::math::quantile(boost::math::complement(boost::math::chi_squared_distribution<double>(dof), q));
}

ChiSquareInterval average_chi_square_interval(double probability, int dof, int runs) {
  if (!(probability > 0.0 && probability < 1.0) || dof <= 0 || runs <= 0)
    throw std::domain_error("chi-square interval: need 0 < probability < 1, dof > 0, runs > 0");
  const double tail = 0.5 * (1.0 - probability);
  const double k = static_cast<double>(dof) * runs;
  return {chi_square_quantile(tail, k) / runs, chi_square_quantile(1.0 - tail, k) / runs};
}

ChiSquareThreshold::ChiSquareThreshold(double probability) : tail_(1.0 - probability) {
  if (!(probability > 0.0 && probability < 1.0))
    throw std::invalid_argument("chi-square threshold: probability must be in (0, 1)");
}

ChiSquareThreshold ChiSquareThreshold::in_sigma(double sigma) {
  if (!(sigma > 0.0) || !std::isfinite(sigma))
    throw std::invalid_argument("chi-square threshold: a gate in sigma must be finite and > 0");
  const double tail = chi_square_upper_tail(sigma * sigma, 1.0);
  if (!(tail > 0.0)) throw std::invalid_argument("chi-square threshold: a gate beyond 38 sigma has no tail");
  return ChiSquareThreshold(tail, sigma);
}

}  // namespace uavkf
