#pragma once
// Helpers shared by the test suite: seeded random draws (never the clock) and matrix checks.
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf::test {

inline std::mt19937_64& rng() {
  static std::mt19937_64 engine(20261214);
  return engine;
}

template <int N>
Vec<N> randn(int n = N, std::mt19937_64& g = rng()) {
  std::normal_distribution<double> d;
  Vec<N> v(n);
  for (int i = 0; i < n; ++i) v(i) = d(g);
  return v;
}

template <int R, int C>
Mat<R, C> randn_mat(int r = R, int c = C) {
  std::normal_distribution<double> d;
  Mat<R, C> m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = d(rng());
  return m;
}

// A random symmetric positive-definite matrix with eigenvalues of order `scale`.
template <int N>
Mat<N, N> random_spd(int n = N, double scale = 1.0) {
  const Mat<N, N> A = randn_mat<N, N>(n, n);
  return scale * (A * A.transpose() / n + 0.5 * Mat<N, N>::Identity(n, n));
}

// Draw from N(mean, P) with a Cholesky factor.
template <int N>
Vec<N> sample(const Vec<N>& mean, const Mat<N, N>& P, std::mt19937_64& g) {
  const Mat<N, N> L = P.llt().matrixL();
  return mean + L * randn<N>(static_cast<int>(mean.size()), g);
}

template <class A, class B>
double max_abs_diff(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

template <class M>
::testing::AssertionResult IsSymmetricPsd(const M& P) {
  if (is_symmetric_psd(P)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "not symmetric PSD:\n" << P;
}

}  // namespace uavkf::test
