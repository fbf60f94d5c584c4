#pragma once
// A per-step statistic (NEES, NIS) averaged over independent Monte Carlo runs. For a
// consistent filter the average of R chi-square(n) draws is chi-square(R·n)/R distributed, so
// at each step it lies inside that distribution's two-sided interval with the interval's
// probability (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4.2, the ANEES and ANIS tests).
#include <cstddef>
#include <span>
#include <vector>

#include "uavkf/core/chi_square.hpp"

namespace uavkf::eval {

/// The per-step averages of a range of steps checked against the interval of their
/// distribution.
struct AverageConsistency {
  ChiSquareInterval interval;  ///< of the average of `runs` chi-square(dof) draws
  double mean = 0.0;           ///< over the checked steps (dof for a consistent filter)
  int inside = 0;              ///< checked steps whose average lies inside the interval
  int steps = 0;               ///< checked steps
  [[nodiscard]] double fraction_inside() const { return static_cast<double>(inside) / steps; }
};

class MonteCarloAverage {
 public:
  /// One run's statistic at every step; every run has the same steps (std::invalid_argument
  /// otherwise).
  void add_run(std::span<const double> per_step);

  [[nodiscard]] int runs() const { return runs_; }
  [[nodiscard]] std::size_t steps() const { return sum_.size(); }
  /// The average over the runs at step k.
  [[nodiscard]] double at(std::size_t k) const { return sum_[k] / runs_; }
  [[nodiscard]] std::vector<double> averages() const;

  /// Steps first_step.. checked against the two-sided `probability` interval of the average
  /// of runs() chi-square(dof) draws (std::invalid_argument without a run or a step to check).
  [[nodiscard]] AverageConsistency check(double probability, int dof, std::size_t first_step = 0) const;

 private:
  std::vector<double> sum_;
  int runs_ = 0;
};

}  // namespace uavkf::eval
