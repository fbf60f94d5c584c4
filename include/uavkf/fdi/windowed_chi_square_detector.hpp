#pragma once
// The windowed chi-square test: the sum of n consecutive NIS is χ²(m·n) without fault (the
// innovations of a consistent filter are white, Mehra 1970), so a bias of b σ on one axis adds
// n·b² to its mean: a fault too small for one sample (b < 3) is seen within n samples.
// Consecutive blocks of n samples, not a sliding window: overlapping windows exceed together,
// so a sliding window set to χ²ₘₙ(1 − p) alarms far less often than p (measured 0.34 p at
// n = 10) and no closed form corrects it. A block's threshold is χ²ₘₙ(1 − n·p), one false alarm
// in 1/(n·p) blocks: p per sample for n·p ≪ 1 (a block cut short by its alarm makes the rate
// n·p over the mean block length, a little above p as n·p grows). The sum only grows within a
// block, so the test alarms as soon as the partial sum crosses it (the block's decision, made
// early), and a new block starts after an alarm.
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "uavkf/core/chi_square.hpp"
#include "uavkf/fdi/decision.hpp"

namespace uavkf::fdi {

class WindowedChiSquareDetector {
 public:
  WindowedChiSquareDetector(int dof, std::size_t window, double false_alarm_per_sample) : window_(window) {
    detail::check_false_alarm(false_alarm_per_sample);
    const double per_block = false_alarm_per_sample * static_cast<double>(window);
    if (window < 1 || !(per_block < 1.0))
      throw std::invalid_argument(
          "windowed chi-square: need a window >= 1 with window * false-alarm rate < 1");
    threshold_ = chi_square_upper_quantile(per_block, static_cast<double>(dof) * static_cast<double>(window));
  }

  Decision add(double nis) {
    Decision d;
    if (!std::isfinite(nis) || nis < 0.0) return d;
    sum_ += nis;
    ++count_;
    d.status = Status::Accepted;
    d.statistic = sum_;
    d.threshold = threshold_;
    d.alarm = sum_ > threshold_;
    if (d.alarm || count_ == window_) reset();
    return d;
  }
  void reset() {
    sum_ = 0.0;
    count_ = 0;
  }
  double threshold() const { return threshold_; }

 private:
  std::size_t window_, count_ = 0;
  double threshold_, sum_ = 0.0;
};

}  // namespace uavkf::fdi
