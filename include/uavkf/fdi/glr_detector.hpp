#pragma once
// The generalised likelihood ratio test for a jump of unknown size and onset in the mean of
// a whitened innovation ν̃ = L⁻¹ν (S = LLᵀ; N(0, I) without fault) (Willsky & Jones 1976,
// IEEE TAC 21(1); Basseville & Nikiforov 1993, sec. 7.2.1). For an onset j within the last W
// samples the jump's maximum-likelihood estimate is the mean of ν̃ⱼ..ν̃ₖ, and twice the
// log-likelihood ratio is
//   gⱼ = ‖Σᵢ₌ⱼᵏ ν̃ᵢ‖² / (k − j + 1),   each χ²(m) without fault;
// the test is g = maxⱼ gⱼ, the onset and the jump are its argument. The threshold is χ²ₘ at
// p/W (Bonferroni over the W onsets): conservative, as the gⱼ are correlated (the measured
// rate is in tests/fdi/test_detectors.cpp). The window restarts after an alarm.
#include <cmath>
#include <stdexcept>

#include "uavkf/core/chi_square.hpp"
#include "uavkf/core/ring_buffer.hpp"
#include "uavkf/core/types.hpp"
#include "uavkf/fdi/decision.hpp"

namespace uavkf::fdi {

/// The onsets a GlrDetector holds by default (its storage: MaxWindow whitened innovations).
inline constexpr std::size_t kGlrMaxWindow = 64;

template <int M, std::size_t MaxWindow = kGlrMaxWindow>
class GlrDetector {
 public:
  GlrDetector(std::size_t window, double false_alarm_per_sample) : window_(window) {
    detail::check_false_alarm(false_alarm_per_sample);
    if (window < 1 || window > MaxWindow)
      throw std::invalid_argument("GLR: window must be in [1, MaxWindow]");
    threshold_ = chi_square_upper_quantile(false_alarm_per_sample / static_cast<double>(window), M);
  }

  Decision add(const Vec<M>& whitened) {
    Decision d;
    if (!whitened.allFinite()) return d;
    if (samples_.size() == window_) samples_.pop_oldest();
    samples_.push(whitened);
    Vec<M> sum = Vec<M>::Zero();
    double best = 0.0;
    for (std::size_t n = 1; n <= samples_.size(); ++n) {  // onsets from the newest back
      sum += samples_[samples_.size() - n];
      const double g = sum.squaredNorm() / static_cast<double>(n);
      if (g > best) {
        best = g;
        onset_back_ = n;
        jump_ = sum / static_cast<double>(n);
      }
    }
    d.status = Status::Accepted;
    d.statistic = best;
    d.threshold = threshold_;
    d.alarm = best > threshold_;
    if (d.alarm) samples_.clear();
    return d;
  }
  void reset() { samples_.clear(); }
  double threshold() const { return threshold_; }
  /// Of the last sample: how many samples back the most likely onset is (1: the sample itself),
  /// and the jump's estimate there (in the whitened innovation's units).
  std::size_t onset_samples_back() const { return onset_back_; }
  const Vec<M>& jump() const { return jump_; }

 private:
  std::size_t window_;
  double threshold_;
  RingBuffer<Vec<M>, MaxWindow> samples_;
  std::size_t onset_back_ = 0;
  Vec<M> jump_ = Vec<M>::Zero();
};

}  // namespace uavkf::fdi
