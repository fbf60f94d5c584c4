#include "uavkf/eval/run_consistency.hpp"

#include <cmath>
#include <limits>

namespace uavkf::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

ChiSquareInterval step_interval_95(int dof) {
  return {chi_square_quantile(0.025, dof), chi_square_quantile(0.975, dof)};
}

RunConsistency::RunConsistency(int nees_dof) : interval_(step_interval_95(nees_dof)) {}

void RunConsistency::add_nees(double nees) {
  ++steps_;
  if (!std::isfinite(nees)) {
    ++failures_;
    return;
  }
  nees_sum_ += nees;
  inside_ += nees >= interval_.lower && nees <= interval_.upper;
}

void RunConsistency::add_nis(double nis) {
  if (!std::isfinite(nis)) return;
  nis_sum_ += nis;
  ++updates_;
}

double RunConsistency::mean_nees() const {
  return steps_ > failures_ ? nees_sum_ / (steps_ - failures_) : kNaN;
}

double RunConsistency::fraction_inside() const { return steps_ > 0 ? inside_ / steps_ : kNaN; }

double RunConsistency::mean_nis() const { return updates_ > 0 ? nis_sum_ / updates_ : kNaN; }

}  // namespace uavkf::eval
