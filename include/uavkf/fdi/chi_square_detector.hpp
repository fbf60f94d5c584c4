#pragma once
// The per-sample chi-square test on the normalised innovation squared: NIS = νᵀS⁻¹ν is χ²(m)
// for a filter without fault, so NIS > χ²ₘ(1 − p) has false-alarm probability p per sample
// (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4; the innovation gate's test, here as a detector).
// Memoryless: it sees large faults at once and a slow drift never.
#include <cmath>

#include "uavkf/core/chi_square.hpp"
#include "uavkf/fdi/decision.hpp"

namespace uavkf::fdi {

class ChiSquareDetector {
 public:
  ChiSquareDetector(int dof, double false_alarm_per_sample)
      : threshold_((detail::check_false_alarm(false_alarm_per_sample),
                    chi_square_upper_quantile(false_alarm_per_sample, dof))) {}

  Decision add(double nis) const {
    Decision d;
    if (!std::isfinite(nis) || nis < 0.0) return d;
    d.status = Status::Accepted;
    d.statistic = nis;
    d.threshold = threshold_;
    d.alarm = nis > threshold_;
    return d;
  }
  double threshold() const { return threshold_; }

 private:
  double threshold_;
};

}  // namespace uavkf::fdi
