#pragma once
// Wald's sequential probability ratio test, repeated, on one normalised innovation
// x = ν/√S for H₀: mean 0 against H₁: mean ±δ (two tests, one per sign). Each accumulates the
// log-likelihood ratio λ ← λ + δ·x − δ²/2 (for +δ) and decides at Wald's boundaries
//   A = ln((1 − β)/α): fault (alarm),   B = ln(β/(1 − α)): no fault,
// restarting from 0 after either (Wald 1945; Basseville & Nikiforov 1993, sec. 4.3.2). Unlike
// the CUSUM, which restarts whenever λ < 0, it needs evidence down to B before it forgets. α
// is per decision; the per-sample rate is α over the mean number of samples a decision takes
// without fault, by Wald's approximation
//   E₀[N] ≈ (α A + (1 − α) B) / (−δ²/2),
// so α is solved for the requested rate (the two signs share it). λ crosses a boundary by an
// overshoot Wald neglects, ρ ≈ 0.583 δ for Gaussian increments of σ δ (Siegmund 1985,
// "Sequential Analysis", sec. 3.1): the test's boundaries are Wald's moved in by ρ, so that it
// stops where Wald's would have (without it the rate was 0.49 of the design, with it 0.96 at
// δ = 1; tests/fdi/test_detectors.cpp).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "uavkf/fdi/decision.hpp"

namespace uavkf::fdi {

class SprtDetector {
 public:
  /// shift_sigma: the alternative's mean in σ; missed_detection: β per decision.
  SprtDetector(double shift_sigma, double false_alarm_per_sample, double missed_detection = 0.01)
      : delta_(shift_sigma) {
    detail::check_false_alarm(false_alarm_per_sample);
    if (!(shift_sigma > 0.0) || !std::isfinite(shift_sigma))
      throw std::invalid_argument("SPRT: shift must be > 0");
    if (!(missed_detection > 0.0 && missed_detection < 0.5))
      throw std::invalid_argument("SPRT: beta must be in (0, 0.5)");
    const double beta = missed_detection, per_side = 0.5 * false_alarm_per_sample;
    const auto rate = [&](double alpha) {
      const double a = std::log((1.0 - beta) / alpha), b = std::log(beta / (1.0 - alpha));
      return alpha / ((alpha * a + (1.0 - alpha) * b) / (-0.5 * delta_ * delta_));
    };
    // The rate grows with α: bisection on log α.
    double lo = -700.0, hi = std::log(0.5);
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (rate(std::exp(mid)) < per_side ? lo : hi) = mid;
    }
    alpha_ = std::exp(lo);
    const double overshoot = 0.583 * delta_;
    upper_ = std::log((1.0 - beta) / alpha_) - overshoot;
    lower_ = std::log(beta / (1.0 - alpha_)) + overshoot;
    if (!(upper_ > 0.0 && lower_ < 0.0))
      throw std::invalid_argument(
          "SPRT: the shift is too large for these rates (a boundary within one overshoot of 0)");
  }

  Decision add(double x) {
    Decision d;
    if (!std::isfinite(x)) return d;
    const double half = 0.5 * delta_ * delta_;
    up_ += delta_ * x - half;
    down_ += -delta_ * x - half;
    d.status = Status::Accepted;
    d.statistic = std::max(up_, down_);
    d.threshold = upper_;
    d.alarm = d.statistic >= upper_;
    direction_ = d.alarm ? (up_ >= down_ ? 1 : -1) : 0;
    if (d.alarm) {
      up_ = down_ = 0.0;
    } else {
      if (up_ <= lower_) up_ = 0.0;  // decided: no fault; the next test starts
      if (down_ <= lower_) down_ = 0.0;
    }
    return d;
  }
  void reset() { up_ = down_ = 0.0; }
  double alpha() const { return alpha_; }            ///< per decision, per sign
  double upper_threshold() const { return upper_; }  ///< A − ρ
  double lower_threshold() const { return lower_; }  ///< B + ρ
  double overshoot() const { return 0.583 * delta_; }
  int direction() const { return direction_; }

 private:
  double delta_, alpha_ = 0.0, upper_ = 0.0, lower_ = 0.0;
  double up_ = 0.0, down_ = 0.0;
  int direction_ = 0;
};

}  // namespace uavkf::fdi
