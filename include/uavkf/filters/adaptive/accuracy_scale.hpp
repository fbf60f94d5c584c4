#pragma once
// Covariance matching of one scale s on a sensor's reported accuracy σ (the innovation form
// of Mehra 1970: E[ν²] = Pzz + s²σ²), for receivers that report accuracies several times their
// real error. A noise-estimating and learning policy on a scalar row whose nominal R is the
// reported σ²: noise() makes it (s σ)², learn() adds the row's (ν² − Pzz)/σ² to a running mean
// over about `rows` rows; s² is that mean clamped to [s_min², 1] — the reported accuracy is
// taken as an upper bound, so a wrong P can make the filter no more confident than s_min
// allows. One object per stream whose rows share the scale (a GNSS fix's position axes).
#include <algorithm>
#include <cmath>

#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

struct AccuracyScaleOptions {
  double initial = 1.0;  ///< the starting scale s
  double rows = 200.0;   ///< averaging length in scalar rows
  double min = 0.1;      ///< s_min
};

class AccuracyScale {
 public:
  AccuracyScale() : AccuracyScale(AccuracyScaleOptions{}) {}
  explicit AccuracyScale(AccuracyScaleOptions o) : mean_(o.initial * o.initial), rows_(o.rows), min_(o.min) {}

  /// The row's nominal R = σ² (remembered for learn()) becomes (s σ)².
  void noise(Mat<1, 1>& R) {
    nominal_variance_ = R(0, 0);
    const double sigma = value() * std::sqrt(R(0, 0));
    R(0, 0) = sigma * sigma;
  }

  // The rows are averaged as they come (a clamp on each would bias the mean of these skewed
  // χ²-like samples); the clamp is on the mean.
  void learn(const UpdateOutcome<1>& o) {
    const double nu = o.nu(0), pzz = o.Pzz(0, 0);
    if (!std::isfinite(nu) || !(nominal_variance_ > 0.0) || !std::isfinite(pzz)) return;
    mean_ += ((nu * nu - pzz) / nominal_variance_ - mean_) / rows_;
  }

  double value() const { return std::sqrt(std::clamp(mean_, min_ * min_, 1.0)); }  ///< s

 private:
  double mean_, rows_, min_;
  double nominal_variance_ = 0.0;
};

}  // namespace uavkf
