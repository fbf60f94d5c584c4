#pragma once
// Page's two-sided CUSUM on one normalised innovation x = ν/√S (N(0, 1) without fault) for a
// mean shift of ±δ (in σ): with the reference k = δ/2,
//   g⁺ ← max(0, g⁺ + x − k),   g⁻ ← max(0, g⁻ − x − k),   alarm when max(g⁺, g⁻) > h
// (Page 1954; Basseville & Nikiforov 1993, "Detection of Abrupt Changes", sec. 2.2). It is the
// optimal test of a shift of δ (Lorden 1971); a drift integrates into it, which the
// per-sample test never sees. h comes from the false-alarm rate through the mean run length
// of one side, computed by Brook & Evans' Markov chain (Biometrika 59(3), 1972): [0, h]
// divided into n cells whose centres are the chain's states (the first, 0, is the atom g = 0),
// the run length from 0 the first element of (I − R)⁻¹1, R the transitions among the states.
// Siegmund's closed form (B&N eq. 5.2.44) is 36% off the simulated rate at δ = 3 (h = 1.9),
// the chain with 100 cells within the simulation's 5%. The two sides together alarm twice as
// often as one.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "uavkf/fdi/decision.hpp"

namespace uavkf::fdi {

/// The mean run length (samples to the first alarm) of the one-sided CUSUM
/// g ← max(0, g + x − k), alarm when g > h, for x ~ N(mean, 1): Brook & Evans' chain with
/// `cells` states.
inline double cusum_run_length(double h, double k, double mean, int cells = 100) {
  if (!(h > 0.0) || !std::isfinite(h) || cells < 2 || !std::isfinite(k) || !std::isfinite(mean))
    throw std::invalid_argument("CUSUM run length: need h > 0, at least 2 cells and finite k and mean");
  const double w = h / (cells - 0.5);  // state i is g = i·w; the atom's cell is [0, w/2)
  const auto Phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(cells, cells);
  for (int i = 0; i < cells; ++i) {
    const double shift = i * w - k + mean;  // g + x − k lands in a cell by x's normal law
    A(i, 0) -= Phi(0.5 * w - shift);
    for (int j = 1; j < cells; ++j) A(i, j) -= Phi((j + 0.5) * w - shift) - Phi((j - 0.5) * w - shift);
  }
  return A.partialPivLu().solve(Eigen::VectorXd::Ones(cells))(0);
}

class CusumDetector {
 public:
  /// shift_sigma: the shift the test is tuned for, in σ of the innovation.
  CusumDetector(double shift_sigma, double false_alarm_per_sample) : k_(0.5 * shift_sigma) {
    detail::check_false_alarm(false_alarm_per_sample);
    if (!(shift_sigma > 0.0) || !std::isfinite(shift_sigma))
      throw std::invalid_argument("CUSUM: shift must be > 0");
    // Each side's run length is twice the pair's; the run length grows with h: bisection
    // (to 1e-4 of h: the rate's error is then far below the chain's own).
    const double target = 2.0 / false_alarm_per_sample;
    double lo = 0.0, hi = 1.0;
    while (cusum_run_length(hi, k_, 0.0) < target) hi *= 2.0;
    while (hi - lo > 1e-4 * hi) {
      const double mid = 0.5 * (lo + hi);
      (cusum_run_length(mid, k_, 0.0) < target ? lo : hi) = mid;
    }
    h_ = hi;
  }

  Decision add(double x) {
    Decision d;
    if (!std::isfinite(x)) return d;
    up_ = std::max(0.0, up_ + x - k_);
    down_ = std::max(0.0, down_ - x - k_);
    d.status = Status::Accepted;
    d.statistic = std::max(up_, down_);
    d.threshold = h_;
    d.alarm = d.statistic > h_;
    direction_ = d.alarm ? (up_ >= down_ ? 1 : -1) : 0;
    if (d.alarm) reset();
    return d;
  }
  void reset() { up_ = down_ = 0.0; }
  double threshold() const { return h_; }
  double reference() const { return k_; }  ///< k = δ/2
  /// The sign of the shift the last alarm found (+1, −1; 0 after a sample without alarm).
  int direction() const { return direction_; }

 private:
  double k_, h_ = 0.0;
  double up_ = 0.0, down_ = 0.0;
  int direction_ = 0;
};

}  // namespace uavkf::fdi
