#pragma once
// Vocabulary types. Every size in uavkf is derived from a state or measurement
// dimension; Eigen::Dynamic is accepted wherever a dimension is.
#include <Eigen/Core>

namespace uavkf {

inline constexpr int Dynamic = Eigen::Dynamic;

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;
template <int R, int C>
using Mat = Eigen::Matrix<double, R, C>;
template <class T, int N>
using VecT = Eigen::Matrix<T, N, 1>;
using VecX = Vec<Dynamic>;
using MatX = Mat<Dynamic, Dynamic>;

// Dimension arithmetic that propagates Eigen::Dynamic.
constexpr int dim_sum(int a, int b) { return (a == Dynamic || b == Dynamic) ? Dynamic : a + b; }
constexpr int dim_scale(int k, int a, int offset = 0) { return a == Dynamic ? Dynamic : k * a + offset; }

/// A zero matrix of a fixed size, or an empty one for a Dynamic dimension: the initial value
/// of state that is sized on first use (Eigen leaves fixed-size storage uninitialised).
template <int R, int C = R>
Mat<R, C> zero_matrix() {
  return Mat<R, C>::Zero(R == Dynamic ? 0 : R, C == Dynamic ? 0 : C);
}

}  // namespace uavkf
