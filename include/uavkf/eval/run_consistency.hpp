#pragma once
// The consistency of one run, step by step: its NEES at every scored step against the per-step
// 95% interval of chi-square(n), and its NIS at every update. A consistent filter's mean NEES is
// n, 95% of its steps lie inside the interval, and its mean NIS is the measurement's dimension.
#include "uavkf/core/chi_square.hpp"

namespace uavkf::eval {

/// The two-sided 95% interval of one chi-square(dof) draw: its 2.5% and 97.5% quantiles (the
/// "in 95%" of the comparison tables, and the bounds their plots draw).
[[nodiscard]] ChiSquareInterval step_interval_95(int dof);

class RunConsistency {
 public:
  /// nees_dof: the dimension of the scored state error (std::domain_error when not > 0).
  explicit RunConsistency(int nees_dof);

  /// One step's NEES (eval/nees.hpp). Not finite — the covariance was not positive definite —
  /// counts as a step outside the interval and as a covariance failure.
  void add_nees(double nees);
  /// One update's NIS (UpdateReport::nis); NaN (no update at this step) is skipped.
  void add_nis(double nis);

  /// Mean over the steps with a finite NEES; NaN when there is none.
  [[nodiscard]] double mean_nees() const;
  /// Fraction of the steps whose NEES lies inside step_interval_95; NaN before any step.
  [[nodiscard]] double fraction_inside() const;
  [[nodiscard]] int covariance_failures() const { return failures_; }
  [[nodiscard]] int steps() const { return steps_; }
  /// Mean over the updates; NaN when there was none.
  [[nodiscard]] double mean_nis() const;

 private:
  ChiSquareInterval interval_;
  double nees_sum_ = 0.0, inside_ = 0.0, nis_sum_ = 0.0;
  int steps_ = 0, failures_ = 0, updates_ = 0;
};

}  // namespace uavkf::eval
