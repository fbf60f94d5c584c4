#pragma once
// Innovation-based adaptive estimation (IAE) of R by covariance matching over a sliding window
// of the last N updates (Mehra 1970; Mohamed & Schwarz 1999, J. Geodesy 73, eqs. 21–22):
//
//   Innovation form   R̂ = (1/N) Σⱼ (νⱼ νⱼᵀ − Pzz,ⱼ)    from E[ν νᵀ] = Pzz + R (Mehra)
//   Residual form     R̂ = (1/N) Σⱼ (rⱼ rⱼᵀ + Pzz⁺ⱼ)    from E[r rᵀ] = R − Pzz⁺ (Mohamed & Schwarz)
//
// The innovation form is unbiased only while the filter's P is right, which it is not while
// R̂ is wrong: from a 10x-wrong start it can overshoot to a tiny R̂ and diverge. The residual
// form is positive definite by construction and contracts onto the true R from either side,
// so it is the default. The nominal R is used until the window is full; an innovation-form
// average that is not positive definite is not applied and is counted. The window storage is
// allocated at construction: no allocation per update for a fixed size M.
#include <cstddef>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"
#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

enum class MatchingForm { Residual, Innovation };

template <int M>
class CovarianceMatchingNoise {
 public:
  CovarianceMatchingNoise() : CovarianceMatchingNoise(50) {}
  explicit CovarianceMatchingNoise(int window, MatchingForm form = MatchingForm::Residual)
      : window_(window), form_(form) {
    if (window < 1) throw std::invalid_argument("covariance matching: window must be >= 1");
    samples_.resize(static_cast<std::size_t>(window));
  }

  void noise(Mat<M, M>& R) {
    if (!started_ || R_hat_.rows() != R.rows()) {
      R_hat_ = R;
      sum_ = Mat<M, M>::Zero(R.rows(), R.cols());
      for (auto& s : samples_) s = sum_;
      filled_ = next_ = rejected_ = 0;
      started_ = true;
    }
    R = R_hat_;
  }

  void learn(const UpdateOutcome<M>& o) {
    Mat<M, M>& slot = samples_[static_cast<std::size_t>(next_)];
    sum_ -= slot;
    if (form_ == MatchingForm::Residual) {
      slot = o.residual * o.residual.transpose() + o.Pzz_post;
    } else {
      slot = o.nu * o.nu.transpose() - o.Pzz;
    }
    sum_ += slot;
    next_ = (next_ + 1) % window_;
    if (filled_ < window_) ++filled_;
    if (next_ == 0) resum();  // once per window: no round-off drift in the running sum
    if (filled_ < window_) return;
    Mat<M, M> candidate = sum_ / static_cast<double>(window_);
    symmetrize(candidate);
    Eigen::LLT<Mat<M, M>> llt(candidate.rows());
    if (factor_llt(candidate, llt)) {
      R_hat_ = candidate;
    } else {
      ++rejected_;
    }
  }

  const Mat<M, M>& estimate() const { return R_hat_; }
  int window() const { return window_; }
  MatchingForm form() const { return form_; }
  int rejected_estimates() const { return rejected_; }  ///< windows not positive definite

 private:
  void resum() {
    sum_.setZero();
    for (const auto& s : samples_) sum_ += s;
  }

  int window_;
  MatchingForm form_;
  std::vector<Mat<M, M>> samples_;
  Mat<M, M> sum_ = zero_matrix<M>();
  Mat<M, M> R_hat_ = zero_matrix<M>();
  int filled_ = 0;
  int next_ = 0;
  int rejected_ = 0;
  bool started_ = false;
};

}  // namespace uavkf
