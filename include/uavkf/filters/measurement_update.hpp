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
template <ManifoldState X>
UAVKF_INLINE bool state_is_finite(const X& x) {
  return all_finite(boxminus(x, x));
}

// A square-root belief's factor is only checked finite (its entries need not satisfy a
// covariance's minors); a covariance must pass may_be_covariance.
template <class Belief>
UAVKF_INLINE bool belief_is_valid(const Belief& b) {
  const auto& P = covariance_storage(b);
  const int n = dof(b.mean);
  if (P.rows() != n || P.cols() != n || !state_is_finite(b.mean)) return false;
  if constexpr (requires { b.sqrt_cov; }) {
    return all_finite(P);
  } else {
    return may_be_covariance(P);
  }
}

// The policy of row i: a std::span holds one per row (per-axis gates), any other policy is
// every row's.
template <class T>
inline constexpr bool kIsSpan = false;
template <class T, std::size_t E>
inline constexpr bool kIsSpan<std::span<T, E>> = true;
template <class Policy>
decltype(auto) row_policy(Policy& p, int i) {
  if constexpr (kIsSpan<std::remove_cv_t<Policy>>) {
    return (p[static_cast<std::size_t>(i)]);
  } else {
    return (p);
  }
}

// A sequential row's belief for correct(): the shared covariance, corrected in place, and the
// step in the prior's tangent space, where the rows' steps add (one linearisation for all).
template <class Belief, bool kSqrt>
struct RowBelief {
  using State = TangentOf<typename Belief::State>;
  State mean;
  CovOf<typename Belief::State>& cov;
};
template <class Belief>
struct RowBelief<Belief, true> {
  using State = TangentOf<typename Belief::State>;
  State mean;
  CovOf<typename Belief::State>& sqrt_cov;
};

template <int M>
UAVKF_INLINE bool measurement_is_valid(const Vec<M>& z, const Mat<M, M>& R, int m) {
  return z.size() == m && R.rows() == m && R.cols() == m && all_finite(z) && all_finite(R);
}

template <class Derived, class Belief>
class MeasurementUpdates {
 public:
  using X = typename Belief::State;
  static constexpr int N = kDof<X>;

  /// Batch update with one correction policy (Standard, ChiSquareGate, ...).
  template <class Hm, class Policy = Standard>
  requires MeasurementModel<Hm, X>
  [[nodiscard]] UpdateReport<Hm::kDim> update(Belief& belief, const Hm& h, const MeasVec<Hm, X>& z,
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
    auto residual = [](const Vec<M>& a, const Vec<M>& b) { return measurement_residual<Hm, M>(a, b); };
    return correct(belief, moments_at, self().iterations(), kIterationTolerance, z, R, residual, policy);
  }

  /// Sequential update (one linearisation, also for the IEKF): R is decorrelated (a diagonal
  /// R by its σ, any other by its Cholesky factor: R = L Lᵀ, z̃ = L⁻¹ z) and the whitened rows
  /// are fused one at a time, each through correct() as a scalar with R̃ = 1 and every hook of
  /// its policy — one policy for all rows, or a std::span of one per row (per-axis gates). An
  /// adaptive policy per row therefore estimates a scale on its row's nominal noise (R̃ = 1 is
  /// R_ii for a diagonal R). The remaining rows' moments are conditioned on each fused row with
  /// the S it used, so with Standard the result equals the batch update exactly for linear
  /// models (the joint Gaussian of x and z is conditioned row by row), for every filter alike.
  template <class Hm, class Policy = Standard>
  requires MeasurementModel<Hm, X>
  [[nodiscard]] SequentialReport<Hm::kDim> update_sequential(Belief& belief, const Hm& h,
                                                             const MeasVec<Hm, X>& z, const MeasCov<Hm, X>& R,
                                                             Policy&& policy = {}) const {
    constexpr int M = Hm::kDim;
    using RowPolicy = std::remove_cvref_t<decltype(row_policy(policy, 0))>;
    static_assert(M == 1 || !GainProjectingPolicy<RowPolicy, N, 1>,
                  "rows are conditioned on each other through the Kalman gain: fuse a projected "
                  "(consider) gain of several rows with update()");
    const int m = measurement_dim<Hm, X>(h);
    SequentialReport<M> report;
    if constexpr (M == Dynamic) {
      report.row_status.assign(std::max(m, 0), Status::InvalidInput);
    } else {
      report.row_status.fill(Status::InvalidInput);
    }
    report.innovation = report.innovation_variance = report.nis = report.weight =
        Vec<M>::Zero(std::max(m, 0));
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

    // The rows correct the belief's covariance in place (one copy per update restores it
    // when a row fails) and add their steps in the prior's tangent space.
    const CovOf<X> P_prior = covariance_storage(belief);
    constexpr bool kSqrt = requires { belief.sqrt_cov; };
    RowBelief<Belief, kSqrt> row{TangentOf<X>::Zero(dof(belief.mean)), covariance_storage(belief)};
    const Mat<1, 1> R_white{1.0};
    const auto difference = [](const Vec<1>& a, const Vec<1>& b) -> Vec<1> { return a - b; };
    report.status = Status::GatedOut;
    for (int i = 0; i < m; ++i) {
      const auto row_moments = [&](const TangentOf<X>&, MeasurementMoments<N, 1>& out) {
        out.z_hat.setZero();
        out.Pzz(0, 0) = Pzz(i, i);
        out.C = C.col(i);
        return true;
      };
      Mat<1, 1> S_used = Mat<1, 1>::Zero();
      const UpdateReport<1> r = correct(row, row_moments, 1, 0.0, Vec<1>(nu(i)), R_white, difference,
                                        row_policy(policy, i), &S_used);
      report.innovation(i) = r.innovation(0);
      report.innovation_variance(i) = r.S(0, 0);
      report.nis(i) = r.nis;
      report.weight(i) = r.weight;
      report.test_ratio(i) = r.test_ratio;
      report.row_status[i] = r.status;
      if (r.status == Status::NumericalFailure) {
        covariance_storage(belief) = P_prior;
        report.status = Status::NumericalFailure;
        return report;
      }
      if (r.status != Status::Accepted) continue;
      ++report.fused;
      // Condition the remaining joint moments on row i (gain [c_i; Pzz_i] / s).
      const double s = S_used(0, 0);
      const Mat<N, 1> c_i = C.col(i);
      const Vec<M> pzz_col = Pzz.col(i);
      nu -= pzz_col * (nu(i) / s);
      C -= c_i * (pzz_col.transpose() / s);
      Pzz -= pzz_col * (pzz_col.transpose() / s);
    }
    if (report.fused == 0) return report;
    if (!all_finite(row.mean)) {
      covariance_storage(belief) = P_prior;
      report.status = Status::NumericalFailure;
      return report;
    }
    belief.mean = boxplus(belief.mean, row.mean);
    report.status = Status::Accepted;
    return report;
  }

 private:
  static constexpr double kIterationTolerance = 1e-10;  // tangent-norm change ending iteration
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace uavkf
