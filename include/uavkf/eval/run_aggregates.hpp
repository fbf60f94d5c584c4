#pragma once
// A figure aggregated over the runs of a campaign: runs without it (NaN) do not count.
#include <cmath>
#include <limits>
#include <vector>

namespace uavkf::eval {

/// The mean of the finite values added (the runs that have the figure); NaN when none is.
class FiniteMean {
 public:
  void add(double x) {
    if (std::isfinite(x)) sum_ += x, ++n_;
  }
  [[nodiscard]] double value() const { return n_ ? sum_ / n_ : std::numeric_limits<double>::quiet_NaN(); }

 private:
  double sum_ = 0.0;
  int n_ = 0;
};

/// The median of the finite values; NaN when there is none.
[[nodiscard]] double finite_median(std::vector<double> values);

}  // namespace uavkf::eval
