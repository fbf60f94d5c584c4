#pragma once
// Seeded Gaussian draws for the Monte Carlo drivers: deterministic for a seed (never the
// clock), one std::mt19937_64 stream per sampler.
#include <cstdint>
#include <random>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf::eval {

/// Lower Cholesky factor of a covariance; std::invalid_argument when it is not positive definite.
template <int N>
[[nodiscard]] Mat<N, N> cholesky_factor(const Mat<N, N>& A) {
  Eigen::LLT<Mat<N, N>> llt;
  if (!factor_llt(A, llt)) throw std::invalid_argument("covariance is not positive definite");
  return llt.matrixL();
}

/// Samples of N(0, L Lᵀ) as L w, w ~ N(0, I), from a seeded std::mt19937_64.
class GaussianSampler {
 public:
  explicit GaussianSampler(std::uint64_t seed) : rng_(seed) {}
  template <int N>
  [[nodiscard]] Vec<N> operator()(const Mat<N, N>& L) {
    Vec<N> w;
    for (double& wi : w) wi = normal_(rng_);
    return L * w;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

}  // namespace uavkf::eval
