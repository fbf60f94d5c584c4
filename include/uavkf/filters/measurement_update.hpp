#pragma once
// The measurement-update interface every filter shares (CRTP mixin). A filter supplies only
// how it computes the moments:
//
//   template <class Hm> bool measurement_moments(const Belief& prior, const Hm& h,
//                                                const X& point, MeasurementMoments<N, M>&) const;
//   int iterations() const;    // linearisations per update (1 unless iterated)
//
// and receives batch and sequential updates, input validation and reports. The measurement
// size comes from the model, so one filter takes a 3-D GNSS position now and a 6-D
// position+velocity fix next, or a Dynamic-size model whose size changes per call.
#include <algorithm>
#include <limits>
#include <span>
#include <type_traits>

#include "uavkf/core/model.hpp"
#include "uavkf/filters/correction.hpp"

namespace uavkf {

// A state is finite when its self-difference is: NaN/Inf in any coordinate (vector or
// quaternion) propagates through boxminus.
template <ManifoldState X> bool state_is_finite(const X& x) { return all_finite(boxminus(x, x)); }

template <class Belief> bool belief_is_valid(const Belief& b) {
  const auto& P = covariance_storage(b);
  const int n = dof(b.mean);
  return P.rows() == n && P.cols() == n && all_finite(P) && state_is_finite(b.mean);
}

// The policy of row i: a std::span holds one per row (per-axis gates), any other policy is
// every row's.
template <class T> inline constexpr bool kIsSpan = false;
template <class T, std::size_t E> inline constexpr bool kIsSpan<std::span<T, E>> = true;
template <class Policy> decltype(auto) row_policy(Policy& p, int i) {
  if constexpr (kIsSpan<std::remove_cv_t<Policy>>) {
    return (p[static_cast<std::size_t>(i)]);
  } else {
    return (p);
  }
}

template <int M> bool measurement_is_valid(const Vec<M>& z, const Mat<M, M>& R, int m) {
  return z.size() == m && R.rows() == m && R.cols() == m && all_finite(z) && all_finite(R);
}

template <class Derived, class Belief> class MeasurementUpdates {
 public:
  using X = typename Belief::State;
  static constexpr int N = kDof<X>;

  /// Batch update with one correction policy (Standard, ChiSquareGate, ...).
  template <class Hm, class Policy = Standard>
    requires MeasurementModel<Hm, X>
  UpdateReport<Hm::kDim> update(Belief& belief, const Hm& h, const MeasVec<Hm, X>& z,
                                const MeasCov<Hm, X>& R, Policy&& policy = {}) const {
    constexpr int M = Hm::kDim;
    UpdateReport<M> report;
    const int m = measurement_dim<Hm, X>(h);
    if (!belief_is_valid(belief) || !measurement_is_valid<M>(z, R, m)) {
      report.innovation = Vec<M>::Zero(z.size());
      report.S = Mat<M, M>::Zero(z.size(), z.size());
      return report;  // Status::InvalidInput
    }
    // correct() writes the belief only after its last linearisation, so the moments may
    // read it as the prior without a copy.
    auto moments_at = [&](const X& point, MeasurementMoments<N, M>& out) {
      return self().measurement_moments(belief, h, point, out);
    };
    auto residual = [](const Vec<M>& a, const Vec<M>& b) {
      return measurement_residual<Hm, M>(a, b);
    };
    return correct(belief, moments_at, self().iterations(), kIterationTolerance, z, R, residual,
                   policy);
  }

  /// Sequential update (one linearisation, also for the IEKF): R is decorrelated by its Cholesky factor (R = L Lᵀ, z̃ = L⁻¹ z) and the
  /// whitened rows are fused one at a time, each through the policy as a scalar measurement
  /// — one policy for all rows, or a std::span of one per row (per-axis gates).
  /// The remaining rows' moments are conditioned on each fused row, so with Standard the
  /// result equals the batch update exactly for linear models (the joint Gaussian of x and z
  /// is conditioned row by row), for every filter alike. A scalar row's gain is K = c/s, so
  /// Joseph's P − KCᵀ − CKᵀ + KSKᵀ is the rank-one P − c cᵀ/s, applied in place (PX4 EKF2's
  /// sequential fusion does the same), the diagonal checked after every row.
  template <class Hm, class Policy = Standard>
    requires MeasurementModel<Hm, X>
  SequentialReport<Hm::kDim> update_sequential(Belief& belief, const Hm& h,
                                               const MeasVec<Hm, X>& z, const MeasCov<Hm, X>& R,
                                               Policy&& policy = {}) const {
    constexpr int M = Hm::kDim;
    using P = std::remove_cvref_t<decltype(row_policy(policy, 0))>;
    static_assert(!NoiseEstimatingPolicy<P, 1> && !LearningPolicy<P, 1>,
                  "adaptive policies estimate the full R of a measurement: use update()");
    const int m = measurement_dim<Hm, X>(h);
    SequentialReport<M> report;
    if constexpr (M == Dynamic) {
      report.row_status.assign(std::max(m, 0), Status::InvalidInput);
    } else {
      report.row_status.fill(Status::InvalidInput);
    }
    report.innovation = report.innovation_variance = report.nis = report.weight = Vec<M>::Zero(std::max(m, 0));
    report.test_ratio = Vec<M>::Constant(std::max(m, 0), std::numeric_limits<double>::quiet_NaN());
    if (!belief_is_valid(belief) || !measurement_is_valid<M>(z, R, m)) return report;
    if constexpr (kIsSpan<std::remove_cvref_t<Policy>>) {
      if (static_cast<int>(policy.size()) != m) return report;
    }

    // R must be positive definite to decorrelate; a diagonal R (independent axes, the common
    // case) whitens by its σ alone, any other by its Cholesky factor.
    const bool diagonal_R = R.isDiagonal(0.0);
    Eigen::LLT<Mat<M, M>> R_llt(m);
    if (diagonal_R ? !(R.diagonal().array() > 0.0).all() : !factor_llt(R, R_llt)) return report;
    auto mo = MeasurementMoments<N, M>::zero(dof(belief.mean), m);
    if (!self().measurement_moments(belief, h, belief.mean, mo) || !mo.is_finite()) {
      report.status = Status::NumericalFailure;
      return report;
    }
    // Whitened joint moments: ν̃ = L⁻¹ν, P̃zz = L⁻¹ Pzz L⁻ᵀ, C̃ = C L⁻ᵀ, R̃ = I.
    Vec<M> nu = measurement_residual<Hm, M>(z, mo.z_hat);
    Mat<M, M> Pzz(m, m);
    Mat<N, M> C(dof(belief.mean), m);
    if (diagonal_R) {
      const Vec<M> inv_sigma = R.diagonal().cwiseSqrt().cwiseInverse();
      nu = nu.cwiseProduct(inv_sigma);
      Pzz = inv_sigma.asDiagonal() * mo.Pzz * inv_sigma.asDiagonal();
      C = mo.C * inv_sigma.asDiagonal();
    } else {
      const auto L = R_llt.matrixL();
      nu = L.solve(nu);
      Pzz = L.solve(L.solve(mo.Pzz).transpose());
      C = L.solve(mo.C.transpose()).transpose();
    }

    // The rows correct the belief's covariance in place; a failing row restores it.
    constexpr bool kSqrt = requires { belief.sqrt_cov; };
    auto& P_work = covariance_storage(belief);
    const CovOf<X> P_prior = P_work;
    TangentOf<X> dx = TangentOf<X>::Zero(dof(belief.mean));
    report.status = Status::GatedOut;
    for (int i = 0; i < m; ++i) {
      Mat<1, 1> pzz_i{Pzz(i, i)}, r_eff{1.0}, r{1.0};
      Vec<1> nu_i{nu(i)};
      Mat<1, 1> s{Pzz(i, i) + 1.0};
      const double nis = nu_i(0) * nu_i(0) / s(0, 0);
      report.innovation(i) = nu_i(0);
      report.innovation_variance(i) = s(0, 0);
      report.nis(i) = nis;
      const Decision d = decide<1>(row_policy(policy, i), Innovation<1>{nu_i, pzz_i, r, nis, 0}, r_eff);
      report.test_ratio(i) = d.test_ratio;
      if (!d.accept) {
        report.row_status[i] = Status::GatedOut;
        continue;
      }
      Mat<1, 1> s_eff{Pzz(i, i) + r_eff(0, 0)};
      const Mat<N, 1> c_i = C.col(i);
      bool ok = s_eff(0, 0) > 0.0 && std::isfinite(s_eff(0, 0));
      if constexpr (kSqrt) {
        Eigen::LLT<Mat<1, 1>> s_llt;
        ok = ok && factor_llt(s_eff, s_llt) &&
             correct_covariance<X, 1>(P_work, belief, Mat<N, 1>(c_i / s_eff(0, 0)), s_eff, s_llt, c_i);
      } else if (ok) {
        // c cᵀ/s as u uᵀ, u = c/√s: exactly symmetric (u_a u_b = u_b u_a), so P stays so.
        const Mat<N, 1> u = c_i / std::sqrt(s_eff(0, 0));
        P_work.noalias() -= u * u.transpose();
        ok = (P_work.diagonal().array() >= 0.0).all();  // false for NaN too; overflow shows here first
      }
      if (!ok) {
        P_work = P_prior;
        report.status = Status::NumericalFailure;
        report.row_status[i] = Status::NumericalFailure;
        return report;
      }
      // Condition the remaining joint moments on row i (gain [c_i; Pzz_i] / s_eff).
      const double gain_nu = nu(i) / s_eff(0, 0);
      dx += c_i * gain_nu;
      const Vec<M> pzz_col = Pzz.col(i);
      nu -= pzz_col * gain_nu;
      C -= c_i * (pzz_col.transpose() / s_eff(0, 0));
      Pzz -= pzz_col * (pzz_col.transpose() / s_eff(0, 0));
      report.weight(i) = d.weight;
      report.row_status[i] = Status::Accepted;
      ++report.fused;
    }
    if (report.fused == 0) return report;
    if (!all_finite(dx)) {
      P_work = P_prior;
      report.status = Status::NumericalFailure;
      return report;
    }
    belief.mean = boxplus(belief.mean, dx);
    report.status = Status::Accepted;
    return report;
  }

 private:
  static constexpr double kIterationTolerance = 1e-10;  // tangent-norm change ending iteration
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace uavkf
