#pragma once
// The single correction every filter uses, written once on the moments (ẑ, Pzz, C):
//
//   S = Pzz + R_eff,  K = C S⁻¹ (by S's factor, never S⁻¹),  x⁺ = x ⊞ K ν,
//   P⁺ = P − K Cᵀ − C Kᵀ + K S Kᵀ.
//
// With C = PHᵀ and Pzz = HPHᵀ the covariance line is exactly the Joseph form
// (I − KH) P (I − KH)ᵀ + K R Kᵀ (Bucy & Joseph 1968), expanded so it needs no H and holds for
// the UKF too. For the Kalman gain it is P − C S⁻¹ Cᵀ, and with S = L D Lᵀ (ldlt_factor,
// core/numerics.hpp), G = L D^½ and the whitened cross-covariance W = G⁻¹ Cᵀ (M×N) both lines
// need neither K nor S⁻¹:
//
//   K ν = Wᵀ (G⁻¹ ν),   P⁺ = P − Wᵀ W,
//
// the rank-M generalisation of the rank-one P − u uᵀ, u = c/√s, of one row (the INS fuses ~10
// per GNSS fix). Each entry of Wᵀ W is a dot product of two columns of W, so P⁺ is exactly
// symmetric without a symmetrisation, and it is applied in place after its new diagonal
// P_jj − ‖W_:j‖² was checked non-negative (false for NaN too): no copy of P. This is the
// path of every policy that keeps the Kalman gain, in n²m + nm² flops where the expansion
// takes ~3n²m. A policy that projects the gain (consider states, filters/consider_states.hpp)
// makes K no longer the Kalman gain, so its covariance takes the general expansion, which
// like Joseph holds for any gain. A square-root belief is corrected by Cholesky downdates of
// its factor with the rows of W (the columns of K G: the update step of Van der Merwe & Wan
// 2001) instead; that needs the Kalman gain.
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

// P⁺ = P − Wᵀ W for the Kalman gain (W = G⁻¹ Cᵀ), in place; false (P untouched) when a new
// variance would be negative or NaN.
template <int N, int M>
UAVKF_INLINE bool correct_covariance_whitened(Mat<N, N>& P, const Mat<M, N>& W) {
  const Vec<N> variances = P.diagonal() - W.colwise().squaredNorm().transpose();
  if (!(variances.array() >= 0.0).all()) return false;
  P.noalias() -= W.transpose() * W;
  P.diagonal() = variances;  // the values checked (the product sums in another order)
  return true;
}

// P⁺ = P − K Cᵀ − C Kᵀ + K S Kᵀ for any gain, in place; false (P untouched) on numerical failure.
template <int N, int M>
bool correct_covariance_joseph(Mat<N, N>& P, const Mat<N, M>& K, const Mat<M, M>& S_eff, const Mat<N, M>& C) {
  const Mat<N, N> KCt = K * C.transpose();
  Mat<N, N> P_new = P - KCt - KCt.transpose() + K * S_eff * K.transpose();
  symmetrize(P_new);
  if (!all_finite(P_new) || (P_new.diagonal().array() < 0.0).any()) return false;
  P = P_new;
  return true;
}

// The Cholesky factor L of P⁺ = L Lᵀ − Wᵀ W (Kalman gain only: K G = C G⁻ᵀ = Wᵀ), by a
// downdate per row of W; false (L untouched) when a downdate fails.
template <int N, int M>
bool correct_sqrt_covariance(Mat<N, N>& L_out, const Mat<M, N>& W) {
  Mat<N, N> L = L_out;
  for (Eigen::Index j = 0; j < W.rows(); ++j) {
    if (!cholupdate(L, Vec<N>(W.row(j).transpose()), -1.0)) return false;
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
[[nodiscard]] UAVKF_INLINE UpdateReport<M> correct(Belief& belief, MomentsAt&& moments_at, int max_iterations,
                                                   double tolerance, const Vec<M>& z, const Mat<M, M>& R,
                                                   Residual&& residual, Policy&& policy,
                                                   Mat<M, M>* S_used = nullptr) {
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

  // Sized, not initialised: every iteration writes them before any read, and the commit
  // after the loop reads the last iteration's (a fixed-size zero fill compiles to a
  // `rep stos`, 22% of the samples of an n=6 update's own code in its profile).
  auto mo = MeasurementMoments<N, M>::sized(n, m);
  Mat<M, M> R_eff, S_reweighted;
  LdltFactor<M> S_factor;  // of S_eff
  const Mat<M, M>* S_eff = &report.S;
  Mat<M, N> W;  // G⁻¹ Cᵀ (the Kalman gain's paths)
  Mat<N, M> K;  // the projected gain
  Vec<M> nu_white;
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
    report.S = mo.Pzz + R_nom;
    symmetrize(report.S);
    S_eff = &report.S;
    if (!ldlt_factor(report.S, S_factor)) {
      report.status = Status::NumericalFailure;
      return report;
    }
    nu_white = report.innovation;
    whiten(S_factor, nu_white);
    report.nis = nu_white.squaredNorm();  // νᵀ S⁻¹ ν = ‖G⁻¹ν‖²

    R_eff = R_nom;
    decision = decide<M>(policy, Innovation<M>{report.innovation, mo.Pzz, R_nom, report.nis, it}, R_eff);
    report.weight = decision.accept ? decision.weight : 0.0;
    report.test_ratio = decision.test_ratio;
    if (!decision.accept) {
      report.status = Status::GatedOut;
      return report;
    }
    if (R_eff != R_nom) {  // the policy re-weighted: factor the new S
      S_reweighted = mo.Pzz + R_eff;
      symmetrize(S_reweighted);
      S_eff = &S_reweighted;
      if (!ldlt_factor(S_reweighted, S_factor)) {
        report.status = Status::NumericalFailure;
        return report;
      }
    }
    TangentOf<X> dx;
    if constexpr (kProjectsGain) {
      K = ldlt_solve(S_factor, mo.C.transpose()).transpose();  // K = C S⁻¹, S symmetric
      policy.project_gain(K);
      dx.noalias() = K * report.innovation;
    } else {
      if (S_eff != &report.S) {  // re-weighted: whiten with the new factor
        nu_white = report.innovation;
        whiten(S_factor, nu_white);
      }
      W = mo.C.transpose();
      whiten(S_factor, W);
      dx.noalias() = W.transpose() * nu_white;  // K ν = C S⁻¹ ν = Wᵀ G⁻¹ ν
    }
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
    corrected = correct_sqrt_covariance<N, M>(belief.sqrt_cov, W);
  } else if constexpr (kProjectsGain) {
    corrected = correct_covariance_joseph<N, M>(belief.cov, K, *S_eff, mo.C);
  } else {
    corrected = correct_covariance_whitened<N, M>(belief.cov, W);
  }
  if (!corrected) {
    report.status = Status::NumericalFailure;
    return report;
  }
  belief.mean = posterior;
  report.status = Status::Accepted;
  if (S_used) *S_used = *S_eff;
  if constexpr (LearningPolicy<std::remove_cvref_t<Policy>, M>) {
    MeasurementPosterior<M> post;
    measurement_posterior<M>(report.innovation, mo.Pzz, S_factor, post);
    policy.learn(UpdateOutcome<M>{report.innovation, mo.Pzz, R_eff, post.residual, post.Pzz, report.nis});
  }
  return report;
}

}  // namespace uavkf
