#pragma once
// Fading memory (Fagin 1964; Sorenson & Sacks 1971): the prediction P⁻ = λ F P Fᵀ + Q with
// λ ≥ 1 discounts old information geometrically, so model error (unmodelled manoeuvres, a
// too-small Q) cannot make the filter overconfident. λ F P Fᵀ = F (λ P) Fᵀ, and the same holds
// for the UKF's sigma points, so fading is one step before any filter's predict():
//
//   apply_fading_memory(belief, λ);  filter.predict(belief, dt);
//
// AdaptiveFading chooses λ from the innovations instead, in the spirit of the strong
// tracking filter's suboptimal fading factor (Zhou & Frank 1996): with V the innovation
// covariance estimated with forgetting b, inflate the predicted measurement covariance until
// it explains the innovations actually seen, tr(λ Pzz⁰) = tr(V − R). The Pzz seen already
// carries the factor λₖ used for it, so Pzz⁰ = Pzz / λₖ and
//
//   λₖ₊₁ = clamp(λₖ · tr(V − R) / tr(Pzz), 1, max_factor).
//
// (Zhou & Frank separate HQHᵀ from HFPFᵀHᵀ; the moments do not, so Q is faded too: λ is a
// little larger than theirs when Q dominates Pzz.)
#include <algorithm>
#include <cmath>

#include "uavkf/core/gaussian.hpp"
#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

template <ManifoldState X>
void apply_fading_memory(Gaussian<X>& b, double lambda) {
  b.cov *= lambda;
}
template <ManifoldState X>
void apply_fading_memory(SqrtGaussian<X>& b, double lambda) {
  b.sqrt_cov *= std::sqrt(lambda);
}

template <int M>
class AdaptiveFading {
 public:
  /// forgetting b of the innovation covariance estimate; max_factor caps λ.
  AdaptiveFading() = default;
  explicit AdaptiveFading(double forgetting, double max_factor = 100.0)
      : b_(forgetting), max_factor_(max_factor) {}

  void learn(const UpdateOutcome<M>& o) {
    const Mat<M, M> sample = o.nu * o.nu.transpose();
    V_ = started_ && V_.rows() == sample.rows() ? Mat<M, M>(b_ * V_ + (1.0 - b_) * sample) : sample;
    started_ = true;
    const double pzz = o.Pzz.trace();
    const double excess = (V_ - o.R_used).trace();
    if (pzz > 0.0) factor_ = std::clamp(factor_ * excess / pzz, 1.0, max_factor_);
  }

  /// λ for the next prediction.
  double factor() const { return factor_; }

 private:
  double b_ = 0.9;
  double max_factor_ = 100.0;
  Mat<M, M> V_ = zero_matrix<M>();
  double factor_ = 1.0;
  bool started_ = false;
};

}  // namespace uavkf
