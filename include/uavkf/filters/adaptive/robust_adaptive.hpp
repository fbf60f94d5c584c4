#pragma once
// Robust and adaptive together: an adaptive noise estimator supplies R, a robust policy
// decides with it, and the estimator learns only from measurements that are plausible under
// the R it supplied (NIS under the chi-square(m) quantile `learn_probability`). Without that
// guard one 20σ outlier moves a Sage–Husa R̂ by d·400σ²; with the default 0.9999 quantile
// (3.9σ in one dimension) the truncation biases R̂ by under 0.2% on Gaussian data, while a
// too-small initial R̂ still lets most samples through and so recovers.
//
//   RobustAdaptive<SageHusaNoise<2>, HuberWeighting> policy;   // "Huber-SageHusa-KF"
#include <utility>

#include <Eigen/Cholesky>

#include "uavkf/core/chi_square.hpp"
#include "uavkf/core/numerics.hpp"
#include "uavkf/filters/correction_policy.hpp"

namespace uavkf {

template <class Adaptive, class Robust>
class RobustAdaptive {
 public:
  RobustAdaptive() : RobustAdaptive(Adaptive(), Robust()) {}
  explicit RobustAdaptive(Adaptive adaptive, Robust robust = Robust(), double learn_probability = 0.9999)
      : adaptive_(std::move(adaptive)), robust_(std::move(robust)), learn_threshold_(learn_probability) {}

  template <int M>
  requires NoiseEstimatingPolicy<Adaptive, M>
  void noise(Mat<M, M>& R) { adaptive_.noise(R); }

  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>& R_eff) {
    const Decision a = decide<M>(adaptive_, in, R_eff);  // VB refines R_eff first
    if (!a.accept) return a;
    const Mat<M, M> R_adapted = R_eff;
    double nis = in.nis;
    if (R_adapted != in.R) {  // the robust stage judges ν against the R it is given
      Mat<M, M> S = in.Pzz + R_adapted;
      symmetrize(S);
      Eigen::LLT<Mat<M, M>> llt(S.rows());
      if (!factor_llt(S, llt)) return {.accept = false, .weight = 0.0};
      nis = llt.matrixL().solve(in.nu).squaredNorm();
    }
    const Decision r = decide<M>(robust_, Innovation<M>{in.nu, in.Pzz, R_adapted, nis, in.iteration}, R_eff);
    return {r.accept, a.weight * r.weight, r.test_ratio};
  }

  template <int M>
  requires LearningPolicy<Adaptive, M>
  void learn(const UpdateOutcome<M>& o) {
    if (o.nis > learn_threshold_(static_cast<int>(o.nu.size()))) {
      ++skipped_;
      return;
    }
    adaptive_.learn(o);
  }

  const Adaptive& adaptive() const { return adaptive_; }
  const Robust& robust() const { return robust_; }
  int skipped() const { return skipped_; }  ///< updates the estimator did not learn from

 private:
  Adaptive adaptive_;
  Robust robust_;
  ChiSquareThreshold learn_threshold_;
  int skipped_ = 0;
};

}  // namespace uavkf
