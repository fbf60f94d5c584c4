#pragma once
// Chi-square innovation gate (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4) with the test
// ratio PX4 EKF2 records: NIS / γ, where γ is the `probability` quantile of chi-square(m); in
// one dimension that is ν² / (gate² · S) with gate = √γ in σ. A ratio above 1 rejects.
//
// Lock-out: after a genuine jump (a real step in the signal, a re-acquired GNSS) every
// innovation fails the gate and the filter would never see the truth again. After
// `lockout_after` rejections in a row the gate opens: it accepts every measurement, so the
// covariance grown while coasting pulls the estimate onto the new level, and it closes again
// once `reclose_after` innovations in a row are back inside the gate.
#include "uavkf/core/chi_square.hpp"
#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

struct GateOptions {
  double probability = 0.9973;  ///< gate quantile; 0.9973 ≈ 3σ in one dimension
  /// > 0: the gate in standard deviations instead (PX4 EKF2's *_GATE parameters): threshold
  /// σ² for a scalar, whose test ratio is then ν² / (σ² S); the same tail probability in m.
  double sigma = 0.0;
  int lockout_after = 10;  ///< consecutive rejections that open the gate (0: never)
  int reclose_after = 3;   ///< consecutive in-gate innovations that close it again
};

class ChiSquareGate {
 public:
  ChiSquareGate() : ChiSquareGate(GateOptions{}) {}
  explicit ChiSquareGate(GateOptions options)
      : options_(options),
        threshold_(options.sigma > 0.0 ? ChiSquareThreshold::in_sigma(options.sigma)
                                       : ChiSquareThreshold(options.probability)) {}
  explicit ChiSquareGate(double probability) : ChiSquareGate(GateOptions{.probability = probability}) {}

  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>&) {
    const double ratio = in.nis / threshold_(static_cast<int>(in.nu.size()));
    // Gate once per update, on the prior's innovation: iterations refine an accepted update.
    if (in.iteration > 0) return {.test_ratio = ratio};
    const bool inside = ratio <= 1.0;
    if (open_) {
      inside_in_a_row_ = inside ? inside_in_a_row_ + 1 : 0;
      if (inside_in_a_row_ >= options_.reclose_after) open_ = false;
      return {.test_ratio = ratio};
    }
    if (inside) {
      rejected_in_a_row_ = 0;
      return {.test_ratio = ratio};
    }
    if (options_.lockout_after > 0 && ++rejected_in_a_row_ >= options_.lockout_after) {
      open_ = true;  // lock-out: accept this one and the following until they fit again
      rejected_in_a_row_ = inside_in_a_row_ = 0;
      return {.test_ratio = ratio};
    }
    return {.accept = false, .weight = 0.0, .test_ratio = ratio};
  }

  const GateOptions& options() const { return options_; }
  bool recovering() const { return open_; }  ///< true while the gate is open after a lock-out
  int rejected_in_a_row() const { return rejected_in_a_row_; }

 private:
  GateOptions options_;
  ChiSquareThreshold threshold_;
  int rejected_in_a_row_ = 0;
  int inside_in_a_row_ = 0;
  bool open_ = false;
};

}  // namespace uavkf
