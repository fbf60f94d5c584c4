#pragma once
// The consistency verdict of an estimator from its NEES figures (eval/run_consistency.hpp),
// in the words the comparison tables print. The report (python/uavkf/report.py) applies the
// same rules to results.json.
#include <string_view>

namespace uavkf::eval {

enum class Verdict {
  Diverged,       ///< a covariance was not positive definite at some step
  NoCovariance,   ///< the estimator has no covariance (a complementary filter): no NEES
  Overconfident,  ///< mean NEES above kOverconfidentRatio × its dimension
  Pessimistic,    ///< underconfident: mean NEES below kPessimisticRatio × its dimension
  Consistent,     ///< mean NEES near its dimension and ≥ kConsistentInside of the steps inside
  Inconsistent,   ///< mean NEES near its dimension, but too few steps inside
};

/// The thresholds of the verdicts (the comparison tables' footnote prints them).
inline constexpr double kConsistentInside = 0.85;   ///< fraction of steps inside the 95% interval
inline constexpr double kOverconfidentRatio = 1.5;  ///< mean NEES / dimension
inline constexpr double kPessimisticRatio = 1.0 / 1.5;

struct NeesFigures {
  double mean_nees;        ///< NaN without a covariance
  double fraction_inside;  ///< of the steps inside the per-step 95% interval
  int covariance_failures;
};

/// The rules, in order: any covariance failure is Diverged; no mean NEES is NoCovariance;
/// then the ratio of the mean NEES to `dof` (> 1.5 Overconfident, < 1/1.5 Pessimistic); then
/// the fraction inside (≥ 0.85 Consistent, else Inconsistent).
[[nodiscard]] Verdict consistency_verdict(const NeesFigures& figures, int dof);

/// "diverged", "no covariance", "overconfident", "pessimistic", "consistent", "inconsistent".
[[nodiscard]] std::string_view to_string(Verdict verdict);

}  // namespace uavkf::eval
