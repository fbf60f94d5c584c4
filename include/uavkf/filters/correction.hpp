#pragma once
// The single correction every filter uses, written once on the moments (ẑ, Pzz, C):
//
//   S = Pzz + R_eff,  K = C S⁻¹ (by Cholesky solve, never S⁻¹),  x⁺ = x ⊞ K ν,
//   P⁺ = P − K Cᵀ − C Kᵀ + K S Kᵀ.
//
// With C = PHᵀ and Pzz = HPHᵀ the covariance line is exactly the Joseph form
// (I − KH) P (I − KH)ᵀ + K R Kᵀ (Bucy & Joseph 1968), expanded so it needs no H and holds for
// the UKF too. Like Joseph, it holds for any gain and is first-order insensitive to errors in
// K: an error δK changes P⁺ only by δK S δKᵀ. For the Kalman gain it is P − C S⁻¹ Cᵀ, which
// for one row is the rank-one P − u uᵀ, u = c/√s: applied in place, exactly symmetric, it is
// the path of every sequential row (the INS fuses ~10 per GNSS fix). A policy that projects
// the gain (consider states, filters/consider_states.hpp) makes K no longer the Kalman gain,
// so its covariance takes the general expansion. A square-root belief is corrected by
// Cholesky downdates of its factor with the columns of K·chol(S) (the update step of Van der
// Merwe & Wan 2001) instead; that needs the Kalman gain.
//
// Iteration: the moments come from a callable evaluated at a linearisation point, so the
// iterated EKF (Bell & Cathey 1993) re-evaluates them at the latest posterior mean. The
// policy's hooks (filters/correction_policy.hpp) run in order noise → decision and gain
// projection (per linearisation) → learn (once, after the commit). Every failure leaves the
// belief untouched.
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "uavkf/core/gaussian.hpp"
#include "uavkf/core/numerics.hpp"
#include "uavkf/core/update_report.hpp"
#include "uavkf/filters/correction_policy.hpp"
#include "uavkf/filters/measurement_posterior.hpp"
#include "uavkf/filters/moments.hpp"

namespace uavkf {

// P⁺ of a full covariance, in place; false (P untouched) on numerical failure.
template <int N, int M>
bool correct_covariance(Mat<N, N>& P, const Mat<N, M>& K, const Mat<M, M>& S_eff, const Mat<N, M>& C,
                        bool kalman_gain) {
  if (kalman_gain && K.cols() == 1) {
    const Vec<N> u = C.col(0) / std::sqrt(S_eff(0, 0));
    // The new diagonal P_jj − u_j² is checked before the write (false for NaN too).
    if (!((P.diagonal() - u.cwiseAbs2()).array() >= 0.0).all()) return false;
    P.noalias() -= u * u.transpose();
    return true;
  }
  const Mat<N, N> KCt = K * C.transpose();
  Mat<N, N> P_new = P - KCt - KCt.transpose() + K * S_eff * K.transpose();
  symmetrize(P_new);
  if (!all_finite(P_new) || (P_new.diagonal().array() < 0.0).any()) return false;
  P = P_new;
  return true;
}

// The Cholesky factor L of P⁺ = L Lᵀ − (K L_S)(K L_S)ᵀ (Kalman gain only); false (L untouched)
// when a downdate fails.
template <int N, int M>
bool correct_sqrt_covariance(Mat<N, N>& L_out, const Mat<N, M>& K, const Eigen::LLT<Mat<M, M>>& S_llt) {
  const Mat<N, M> U = K * S_llt.matrixL();
  Mat<N, N> L = L_out;
  for (Eigen::Index j = 0; j < U.cols(); ++j) {
    if (!cholupdate(L, Vec<N>(U.col(j)), -1.0)) return false;
  }
  L_out = L;
  return true;
}

template <class Belief>
auto& covariance_storage(Belief& b) {
  if constexpr (requires { b.sqrt_cov; }) {
    return b.sqrt_cov;
  } else {
    return b.cov;
  }
}

// moments_at(point, out) -> bool fills the moments linearised at `point` (relative to the
// prior mean); residual(z, z_hat) is z ⊟ ẑ in measurement space. `S_used`, when given,
// receives the S the gain was computed with (after the policy's re-weighting) on success:
// update_sequential conditions the remaining rows on it.
template <class Belief, int M, class MomentsAt, class Residual, class Policy>
[[nodiscard]] UpdateReport<M> correct(Belief& belief, MomentsAt&& moments_at, int max_iterations,
                                      double tolerance, const Vec<M>& z, const Mat<M, M>& R,
                                      Residual&& residual, Policy&& policy, Mat<M, M>* S_used = nullptr) {
  using X = typename Belief::State;
  constexpr int N = kDof<X>;
  constexpr bool kSqrt = requires { belief.sqrt_cov; };
  constexpr bool kProjectsGain = GainProjectingPolicy<std::remove_cvref_t<Policy>, N, M>;
  static_assert(!(kSqrt && kProjectsGain),
                "a projected (consider) gain needs the full covariance: use a Gaussian belief");
  const int m = static_cast<int>(z.size());
  const int n = dof(belief.mean);

  UpdateReport<M> report;
  report.innovation = Vec<M>::Zero(m);
  report.S = Mat<M, M>::Zero(m, m);

  // R of this update: the policy's estimate when it has one, else the nominal R (no copy).
  constexpr bool kEstimatesNoise = NoiseEstimatingPolicy<std::remove_cvref_t<Policy>, M>;
  Mat<M, M> R_estimate;
  if constexpr (kEstimatesNoise) {
    R_estimate = R;
    policy.noise(R_estimate);
    if (R_estimate.rows() != m || R_estimate.cols() != m || !all_finite(R_estimate)) {
      report.status = Status::NumericalFailure;
      return report;
    }
  }
  const Mat<M, M>& R_nom = kEstimatesNoise ? R_estimate : R;

  // Zero-initialised: the commit after the loop reads the last iteration's values.
  auto mo = MeasurementMoments<N, M>::zero(n, m);
  Mat<M, M> S(m, m), R_eff(m, m), S_eff = Mat<M, M>::Zero(m, m);
  Eigen::LLT<Mat<M, M>> S_llt(m);
  Mat<N, M> K = Mat<N, M>::Zero(n, m);
  X point = belief.mean;
  X posterior = belief.mean;
  Decision decision;

  for (int it = 0; it < std::max(1, max_iterations); ++it) {
    report.iterations = it + 1;
    if (!moments_at(point, mo) || !mo.is_finite()) {
      report.status = Status::NumericalFailure;
      return report;
    }
    report.innovation = residual(z, mo.z_hat);
    S = mo.Pzz + R_nom;
    symmetrize(S);
    report.S = S;
    if (!factor_llt(S, S_llt)) {
      report.status = Status::NumericalFailure;
      return report;
    }
    // A scalar S is its own Cholesky solve: the sequential rows' hot path divides.
    if constexpr (M == 1) {
      report.nis = report.innovation(0) * report.innovation(0) / S(0, 0);
    } else {
      report.nis = S_llt.matrixL().solve(report.innovation).squaredNorm();  // ‖L⁻¹ν‖²
    }

    R_eff = R_nom;
    decision = decide<M>(policy, Innovation<M>{report.innovation, mo.Pzz, R_nom, report.nis, it}, R_eff);
    report.weight = decision.accept ? decision.weight : 0.0;
    report.test_ratio = decision.test_ratio;
    if (!decision.accept) {
      report.status = Status::GatedOut;
      return report;
    }
    S_eff = S;
    if (R_eff != R_nom) {  // the policy re-weighted: factor the new S
      S_eff = mo.Pzz + R_eff;
      symmetrize(S_eff);
      if (!factor_llt(S_eff, S_llt)) {
        report.status = Status::NumericalFailure;
        return report;
      }
    }
    if constexpr (M == 1) {
      K = mo.C / S_eff(0, 0);
    } else {
      K = S_llt.solve(mo.C.transpose()).transpose();  // K = C S⁻¹ with S symmetric
    }
    if constexpr (kProjectsGain) policy.project_gain(K);
    const TangentOf<X> dx = K * report.innovation;
    if (!all_finite(dx)) {
      report.status = Status::NumericalFailure;
      return report;
    }
    posterior = boxplus(belief.mean, dx);
    if (it + 1 < max_iterations) {
      if (boxminus(posterior, point).norm() <= tolerance) break;
      point = posterior;
    }
  }

  bool corrected;
  if constexpr (kSqrt) {
    corrected = correct_sqrt_covariance<N, M>(belief.sqrt_cov, K, S_llt);
  } else {
    corrected = correct_covariance<N, M>(belief.cov, K, S_eff, mo.C, !kProjectsGain);
  }
  if (!corrected) {
    report.status = Status::NumericalFailure;
    return report;
  }
  belief.mean = posterior;
  report.status = Status::Accepted;
  if (S_used) *S_used = S_eff;
  if constexpr (LearningPolicy<std::remove_cvref_t<Policy>, M>) {
    MeasurementPosterior<M> post;
    measurement_posterior<M>(report.innovation, mo.Pzz, S_llt, post);
    policy.learn(UpdateOutcome<M>{report.innovation, mo.Pzz, R_eff, post.residual, post.Pzz, report.nis});
  }
  return report;
}

}  // namespace uavkf
