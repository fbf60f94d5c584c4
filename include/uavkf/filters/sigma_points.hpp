#pragma once
// Sigma-point schemes and the unscented transform on manifolds.
//
// Points: X_0 = x, X_i = x ⊞ (γ L)_i, X_{n+i} = x ⊞ −(γ L)_i, with L Lᵀ = P, i = 1..n, drawn
// in the tangent space (Hertzberg et al. 2013, sec. 4.2). Weights:
//   Merwe scaled (Van der Merwe 2004, eq. 3.11-3.13): λ = α²(n + κ) − n, γ = √(n + λ),
//     Wm_0 = λ/(n + λ), Wc_0 = Wm_0 + 1 − α² + β, W_i = 1/(2(n + λ)).
//   Julier (Julier & Uhlmann 1997): γ = √(n + κ), W_0 = κ/(n + κ), W_i = 1/(2(n + κ)),
//     with κ = 3 − n by default (matches the fourth moment of a Gaussian).
// Means on a manifold are the fixed point of x̄ ← x̄ ⊞ Σ Wm_i (X_i ⊟ x̄) (Hertzberg eq. 21).
#include <array>
#include <cmath>
#include <optional>
#include <type_traits>
#include <vector>

#include "uavkf/core/manifold.hpp"

namespace uavkf {

struct SigmaWeights {
  double gamma;  ///< spread: points at ±γ columns of chol(P)
  double wm0, wc0, wi;
};

struct MerweScaledSigmaPoints {
  double alpha = 1.0;  ///< spread around the mean, 0 < α <= 1
  double beta = 2.0;   ///< prior knowledge of the distribution; 2 is optimal for Gaussians
  double kappa = 0.0;  ///< secondary scaling
  SigmaWeights weights(int n) const {
    const double lambda = alpha * alpha * (n + kappa) - n;
    const double wm0 = lambda / (n + lambda);
    return {std::sqrt(n + lambda), wm0, wm0 + 1.0 - alpha * alpha + beta, 0.5 / (n + lambda)};
  }
};

struct JulierSigmaPoints {
  std::optional<double> kappa;  ///< default 3 − n
  SigmaWeights weights(int n) const {
    const double k = kappa.value_or(3.0 - n);
    const double w0 = k / (n + k);
    return {std::sqrt(n + k), w0, w0, 0.5 / (n + k)};
  }
};

template <class S>
concept SigmaPointScheme = requires(const S& s, int n) {
  { s.weights(n) } -> std::same_as<SigmaWeights>;
};

constexpr int sigma_count(int n) { return dim_scale(2, n, 1); }

// Storage for 2n+1 points of type T: a std::array for fixed n, a vector otherwise (a
// specialisation, not std::conditional_t, which would form std::array<T, -1> for Dynamic).
template <class T, int N>
struct SigmaStorage {
  using type = std::array<T, sigma_count(N)>;
};
template <class T>
struct SigmaStorage<T, Dynamic> {
  using type = std::vector<T>;
};
template <class T, int N>
using SigmaArray = typename SigmaStorage<T, N>::type;

template <class T, int N>
void resize_sigma(SigmaArray<T, N>& a, int n) {
  if constexpr (N == Dynamic) a.resize(2 * n + 1);
}

// Tangent offsets of the sigma points: column j of the result is X_j ⊟ x.
template <int N>
Mat<N, sigma_count(N)> sigma_offsets(const Mat<N, N>& L, double gamma) {
  const auto n = L.rows();
  Mat<N, sigma_count(N)> d(n, 2 * n + 1);
  d.col(0).setZero();
  d.middleCols(1, n) = gamma * L;
  d.middleCols(n + 1, n) = -gamma * L;
  return d;
}

inline double mean_weight(const SigmaWeights& w, Eigen::Index j) { return j == 0 ? w.wm0 : w.wi; }
inline double cov_weight(const SigmaWeights& w, Eigen::Index j) { return j == 0 ? w.wc0 : w.wi; }

// Weighted mean on the manifold; one step is exact for Euclidean states.
template <ManifoldState X, int N>
X sigma_mean(const SigmaArray<X, N>& pts, const SigmaWeights& w) {
  constexpr int kMaxIterations = 20;
  X mean = pts[0];
  const int n = dof(mean);
  for (int it = 0; it < kMaxIterations; ++it) {
    TangentOf<X> step = TangentOf<X>::Zero(n);
    for (std::size_t j = 0; j < pts.size(); ++j)
      step += mean_weight(w, static_cast<Eigen::Index>(j)) * boxminus(pts[j], mean);
    mean = boxplus(mean, step);
    if (EuclideanState<X> || step.norm() < 1e-12) break;
  }
  return mean;
}

}  // namespace uavkf
