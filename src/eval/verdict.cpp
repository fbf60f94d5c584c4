#include "uavkf/eval/verdict.hpp"

#include <cmath>

namespace uavkf::eval {

Verdict consistency_verdict(const NeesFigures& f, int dof) {
  if (f.covariance_failures > 0) return Verdict::Diverged;
  if (!std::isfinite(f.mean_nees)) return Verdict::NoCovariance;
  const double ratio = f.mean_nees / dof;
  if (ratio > kOverconfidentRatio) return Verdict::Overconfident;
  if (ratio < kPessimisticRatio) return Verdict::Pessimistic;
  return f.fraction_inside >= kConsistentInside ? Verdict::Consistent : Verdict::Inconsistent;
}

std::string_view to_string(Verdict v) {
  switch (v) {
    case Verdict::Diverged:
      return "diverged";
    case Verdict::NoCovariance:
      return "no covariance";
    case Verdict::Overconfident:
      return "overconfident";
    case Verdict::Pessimistic:
      return "pessimistic";
    case Verdict::Consistent:
      return "consistent";
    case Verdict::Inconsistent:
      return "inconsistent";
  }
  return "?";
}

}  // namespace uavkf::eval
