#pragma once
// Correction policies decide what to do with an innovation. They see only the moments, so
// every policy works with every filter (KF, EKF, UKF, SR-UKF) without a copy per filter.
//
// A policy is a callable   Decision policy(const Innovation<M>& in, Mat<M, M>& R_eff)
// R_eff arrives equal to R; a policy may inflate it (robust re-weighting) or reject.
#include "uavkf/core/chi_square.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf {

template <int M> struct Innovation {
  const Vec<M>& nu;      ///< z ⊟ ẑ
  const Mat<M, M>& Pzz;  ///< predicted measurement covariance
  const Mat<M, M>& R;    ///< nominal measurement noise
  double nis;            ///< νᵀ (Pzz + R)⁻¹ ν
  int iteration;         ///< 0 on the first linearisation
};

struct Decision {
  bool accept = true;
  double weight = 1.0;  ///< summary of the applied weight, for the report
};

/// The textbook correction: fuse every measurement with its nominal R.
struct Standard {
  template <int M> Decision operator()(const Innovation<M>&, Mat<M, M>&) const { return {}; }
};

/// Chi-square innovation gate: reject when NIS exceeds the `probability` quantile of
/// chi-square(m) (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4). The lock-out recovery of a
/// gated filter belongs to the robust-filter layer. In update_sequential each whitened row is
/// gated on its own against chi-square(1).
class ChiSquareGate {
 public:
  explicit ChiSquareGate(double probability = 0.9973)  // 0.9973 ≈ a 3σ gate in 1-D
      : probability_(probability) {}

  template <int M> Decision operator()(const Innovation<M>& in, Mat<M, M>&) {
    if (in.iteration > 0) return {};  // gate once, on the prior's innovation
    const auto m = static_cast<double>(in.nu.size());
    if (m != dof_) {  // the quantile is iterative: cache it per measurement size
      threshold_ = chi_square_quantile(probability_, m);
      dof_ = m;
    }
    if (in.nis > threshold_) return {false, 0.0};
    return {};
  }
  double probability() const { return probability_; }

 private:
  double probability_;
  double dof_ = -1.0;
  double threshold_ = 0.0;
};

}  // namespace uavkf
