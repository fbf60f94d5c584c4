#pragma once
// Rauch–Tung–Striebel fixed-interval smoother (Rauch, Tung & Striebel 1965), written on the
// moments so the same code smooths the KF, the EKF and the UKF:
//   G_k = C_k,k+1 (P⁻_k+1)⁻¹,   x^s_k = x_k ⊞ G_k (x^s_k+1 ⊟ x⁻_k+1),
//   P^s_k = P_k + G_k (P^s_k+1 − P⁻_k+1) G_kᵀ,
// where C_k,k+1 = cov(x_k, x_k+1) is what predict() writes to its `C_prev_next` output:
// P Fᵀ for the KF/EKF, the sigma-point cross-covariance for the unscented RTS smoother
// (Särkkä, "Unscented Rauch–Tung–Striebel smoother", IEEE TAC 2008, eq. 12-13).
#include <vector>

#include "uavkf/core/gaussian.hpp"
#include "uavkf/core/numerics.hpp"
#include "uavkf/core/status.hpp"

namespace uavkf {

template <ManifoldState X>
class RtsSmoother {
 public:
  /// The first filtered belief (after any update at time 0).
  void start(const Gaussian<X>& filtered) {
    steps_.clear();
    steps_.push_back({filtered, filtered, CovOf<X>::Zero(dof(filtered.mean), dof(filtered.mean))});
  }
  /// One forward step: the prediction to k+1, cov(x_k, x_k+1), and the filtered belief at k+1.
  void add(const Gaussian<X>& predicted, const CovOf<X>& C_prev_next, const Gaussian<X>& filtered) {
    steps_.push_back({predicted, filtered, C_prev_next});
  }
  std::size_t size() const { return steps_.size(); }

  /// Backward pass; `out` receives the smoothed beliefs, oldest first.
  [[nodiscard]] Status smooth(std::vector<Gaussian<X>>& out) const {
    if (steps_.empty()) return Status::InvalidInput;
    std::vector<Gaussian<X>> s(steps_.size());
    s.back() = steps_.back().filtered;
    for (std::size_t k = steps_.size() - 1; k-- > 0;) {
      const Step& next = steps_[k + 1];
      Eigen::LLT<CovOf<X>> llt;
      if (!factor_llt(next.predicted.cov, llt)) return Status::NumericalFailure;
      const CovOf<X> G = llt.solve(next.C_prev_next.transpose()).transpose();
      const Gaussian<X>& f = steps_[k].filtered;
      s[k].mean = boxplus(f.mean, TangentOf<X>(G * boxminus(s[k + 1].mean, next.predicted.mean)));
      s[k].cov = f.cov + G * (s[k + 1].cov - next.predicted.cov) * G.transpose();
      symmetrize(s[k].cov);
      if (!all_finite(s[k].cov)) return Status::NumericalFailure;
    }
    out = std::move(s);
    return Status::Accepted;
  }

 private:
  struct Step {
    Gaussian<X> predicted;
    Gaussian<X> filtered;
    CovOf<X> C_prev_next;
  };
  std::vector<Step> steps_;
};

}  // namespace uavkf
