#pragma once
// What a residual test decides on one sample (fdi/*_detector.hpp), and the false-alarm rate its
// threshold is set from. A test's false-alarm rate is a probability per sample under no fault
// (white innovations of the covariance the filter states: Mehra 1970); for a sequential test
// (CUSUM, SPRT, windowed and GLR tests) it is the inverse of the mean number of samples between
// false alarms (ARL₀, Basseville & Nikiforov 1993, "Detection of Abrupt Changes", sec. 4.1).
#include <limits>
#include <stdexcept>

#include "uavkf/core/status.hpp"

namespace uavkf::fdi {

struct Decision {
  /// Accepted: the sample was tested; InvalidInput: it was not finite (or of the wrong
  /// dimension), and the test's state is as it was.
  Status status = Status::InvalidInput;
  bool alarm = false;  ///< the statistic crossed its threshold (the test then restarts)
  double statistic = std::numeric_limits<double>::quiet_NaN();
  double threshold = std::numeric_limits<double>::quiet_NaN();
};

/// The per-sample false-alarm probability of a rate per hour of flight at `rate_hz` samples
/// per second: one false alarm per hour at 5 Hz is 5.6e-5 per sample.
inline double per_sample_false_alarm(double false_alarms_per_hour, double rate_hz) {
  const double p = false_alarms_per_hour / (3600.0 * rate_hz);
  if (!(p > 0.0 && p < 1.0) || !(rate_hz > 0.0))
    throw std::invalid_argument(
        "false-alarm rate: need false_alarms_per_hour > 0 and rate_hz > 0, below one per sample");
  return p;
}

namespace detail {
inline void check_false_alarm(double p) {
  if (!(p > 0.0 && p < 1.0))
    throw std::invalid_argument("false-alarm probability per sample must be in (0, 1)");
}
}  // namespace detail

}  // namespace uavkf::fdi
