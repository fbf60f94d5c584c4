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

// On the small numerical kernels of a filter step (a 2×2 factor, a 4×4 finiteness check, a
// 3×6 whitening, the correction itself): always inlined into the step. GCC's -O2 heuristics
// otherwise leave them as calls, measured 1.1–1.3× an update's time at n = 4..6
// (../shared/perf side by side). Only the library's own kernels: a model's code is inlined or
// not as the compiler decides (flattening the whole step inlined a Python model's pybind11
// call machinery too: its compile ran for more than 28 minutes). Builds with assertions on (the
// sanitized suite, at -O0 and -O1) are left as they are.
#if defined(__GNUC__) && defined(__OPTIMIZE__) && defined(NDEBUG)
#define UAVKF_INLINE [[gnu::always_inline]] inline
#else
#define UAVKF_INLINE inline
#endif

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
