#pragma once
// Sage–Husa adaptive estimate of the measurement noise R (Sage & Husa 1969), in the
// forgetting-factor form used in navigation (e.g. Yang, He & Xu 2001). With the weight
// d_k = (1 − b) / (1 − b^(k+1)) for the k-th learned update, k = 1, 2, ... (the running mean
// for b → 1, an exponential window of about 1/(1 − b) updates otherwise; the nominal R given
// to the first update() is R̂_0 and counts as one sample):
//
//   R̂_k = (1 − d_k) R̂_{k−1} + d_k (ν νᵀ − Pzz)                      (unbiased, innovation form)
//
// ν νᵀ − Pzz is indefinite for a single sample, so R̂ can lose positive definiteness when P is
// large. Safeguard: a candidate that is not positive definite is replaced by
// (1 − d_k) R̂_{k−1} + d_k (r rᵀ + Pzz⁺), the residual form (r the posterior residual, Pzz⁺
// the posterior measurement covariance), positive definite by construction and with the
// true R as its fixed point.
#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"
#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

template <int M>
class SageHusaNoise {
 public:
  /// forgetting b in (0, 1]: 1 is the running mean over all updates.
  SageHusaNoise() = default;
  explicit SageHusaNoise(double forgetting) : b_(forgetting) {}

  void noise(Mat<M, M>& R) {
    if (!started_ || R_hat_.rows() != R.rows()) {  // first update, or a new measurement size
      R_hat_ = R;
      started_ = true;
      b_power_ = b_;
      count_ = 0;
      fallbacks_ = 0;
    }
    R = R_hat_;
  }

  void learn(const UpdateOutcome<M>& o) {
    ++count_;
    b_power_ *= b_;  // b^(k+1) with k = count_
    const double d = b_ < 1.0 ? (1.0 - b_) / (1.0 - b_power_) : 1.0 / (count_ + 1);
    Mat<M, M> candidate = (1.0 - d) * R_hat_ + d * (o.nu * o.nu.transpose() - o.Pzz);
    symmetrize(candidate);
    Eigen::LLT<Mat<M, M>> llt(candidate.rows());
    if (!factor_llt(candidate, llt)) {
      candidate = (1.0 - d) * R_hat_ + d * (o.residual * o.residual.transpose() + o.Pzz_post);
      symmetrize(candidate);
      ++fallbacks_;
    }
    R_hat_ = candidate;
  }

  const Mat<M, M>& estimate() const { return R_hat_; }
  double forgetting() const { return b_; }
  int safeguard_fallbacks() const { return fallbacks_; }  ///< residual-form replacements so far

 private:
  double b_ = 0.98;
  double b_power_ = 0.98;  ///< b^(k+1)
  int count_ = 0;          ///< k, updates learned from
  Mat<M, M> R_hat_ = zero_matrix<M>();
  bool started_ = false;
  int fallbacks_ = 0;
};

}  // namespace uavkf
