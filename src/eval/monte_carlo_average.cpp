#include "uavkf/eval/monte_carlo_average.hpp"

#include <stdexcept>

namespace uavkf::eval {

void MonteCarloAverage::add_run(std::span<const double> per_step) {
  if (runs_ == 0) sum_.assign(per_step.size(), 0.0);
  if (per_step.size() != sum_.size())
    throw std::invalid_argument("Monte Carlo average: a run has another number of steps than the first");
  for (std::size_t k = 0; k < sum_.size(); ++k) sum_[k] += per_step[k];
  ++runs_;
}

std::vector<double> MonteCarloAverage::averages() const {
  std::vector<double> a(sum_.size());
  for (std::size_t k = 0; k < a.size(); ++k) a[k] = at(k);
  return a;
}

AverageConsistency MonteCarloAverage::check(double probability, int dof, std::size_t first_step) const {
  if (runs_ == 0 || first_step >= sum_.size())
    throw std::invalid_argument("Monte Carlo average: no run, or no step from the first one checked");
  AverageConsistency c{average_chi_square_interval(probability, dof, runs_)};
  for (std::size_t k = first_step; k < sum_.size(); ++k) {
    const double a = at(k);
    c.mean += a;
    c.inside += a >= c.interval.lower && a <= c.interval.upper;
    ++c.steps;
  }
  c.mean /= c.steps;
  return c;
}

}  // namespace uavkf::eval
