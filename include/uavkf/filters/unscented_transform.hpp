#pragma once
// The unscented transform (Julier & Uhlmann 1997) through a process or measurement model,
// written once for the UKF and the square-root UKF. Inputs are the mean and a lower factor L of
// the covariance, so the square-root filter passes its factor and the UKF a fresh Cholesky.
#include "uavkf/core/model.hpp"
#include "uavkf/core/numerics.hpp"
#include "uavkf/filters/moments.hpp"
#include "uavkf/filters/sigma_points.hpp"

namespace uavkf {

template <ManifoldState X>
struct UnscentedPropagation {
  static constexpr int N = kDof<X>;
  X mean;                                ///< weighted mean of the propagated points
  Mat<N, sigma_count(N)> deviations;     ///< Y_j ⊟ mean, column j
  Mat<N, sigma_count(N)> prior_offsets;  ///< X_j ⊟ x, column j (for the smoother gain)
};

// Σ_j Wc_j a_j b_jᵀ over the columns of a and b, as one product (a diag(Wc)) bᵀ.
template <class A, class B>
auto weighted_outer(const A& a, const B& b, const SigmaWeights& w) {
  using Out = Mat<A::RowsAtCompileTime, B::RowsAtCompileTime>;
  typename A::PlainObject aw = a * w.wi;
  aw.col(0) = a.col(0) * w.wc0;
  Out out;
  out.noalias() = aw * b.transpose();
  return out;
}

template <ProcessModel Fm>
bool unscented_propagate(const Fm& f, const typename Fm::State& x, const CovOf<typename Fm::State>& L,
                         double dt, const SigmaWeights& w, UnscentedPropagation<typename Fm::State>& out) {
  using X = typename Fm::State;
  constexpr int N = kDof<X>;
  const int n = dof(x);
  out.prior_offsets = sigma_offsets<N>(L, w.gamma);
  SigmaArray<X, N> pts;
  resize_sigma<X, N>(pts, n);
  for (int j = 0; j < 2 * n + 1; ++j) pts[j] = f(boxplus(x, TangentOf<X>(out.prior_offsets.col(j))), dt);
  out.mean = sigma_mean<X, N>(pts, w);
  out.deviations.resize(n, 2 * n + 1);
  for (int j = 0; j < 2 * n + 1; ++j) out.deviations.col(j) = boxminus(pts[j], out.mean);
  return all_finite(out.deviations);
}

template <class Hm, ManifoldState X>
bool unscented_measurement_moments(const Hm& h, const X& x, const CovOf<X>& L, const SigmaWeights& w,
                                   MeasurementMoments<kDof<X>, Hm::kDim>& out) {
  constexpr int N = kDof<X>;
  constexpr int M = Hm::kDim;
  const int n = dof(x);
  const auto m = out.z_hat.size();
  const Mat<N, sigma_count(N)> offsets = sigma_offsets<N>(L, w.gamma);
  Mat<M, sigma_count(N)> Z(m, 2 * n + 1);
  for (int j = 0; j < 2 * n + 1; ++j) Z.col(j) = h(boxplus(x, TangentOf<X>(offsets.col(j))));
  // Mean taken as offsets from the central point, so wrapped angles average correctly.
  Vec<M> mean_offset = Vec<M>::Zero(m);
  const Vec<M> z0 = Z.col(0);
  for (int j = 1; j < 2 * n + 1; ++j) mean_offset += w.wi * measurement_residual<Hm, M>(Vec<M>(Z.col(j)), z0);
  out.z_hat = z0 + mean_offset;
  for (int j = 0; j < 2 * n + 1; ++j) Z.col(j) = measurement_residual<Hm, M>(Vec<M>(Z.col(j)), out.z_hat);
  out.Pzz = weighted_outer(Z, Z, w);
  out.C = weighted_outer(offsets, Z, w);
  return all_finite(Z);
}

}  // namespace uavkf
