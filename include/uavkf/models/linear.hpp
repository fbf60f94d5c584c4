#pragma once
// Linear-Gaussian models given by their matrices, fixed or Dynamic size: x' = F x + w,
// w ~ N(0, Q);  z = H x + v. Useful for runtime-configured problems and the Python bindings.
#include "uavkf/core/types.hpp"

namespace uavkf {

template <int N>
struct LinearProcess {
  using State = Vec<N>;
  Mat<N, N> transition;  ///< F, independent of dt
  Mat<N, N> noise;       ///< Q per step

  template <class T>
  VecT<T, N> operator()(const VecT<T, N>& x, double) const {
    return transition.template cast<T>() * x;
  }
  const Mat<N, N>& F(double) const { return transition; }
  const Mat<N, N>& Q(double) const { return noise; }
};

template <int M, int N>
struct LinearObservation {
  static constexpr int kDim = M;
  Mat<M, N> matrix;  ///< H
  int dim() const { return static_cast<int>(matrix.rows()); }

  template <class T>
  VecT<T, M> operator()(const VecT<T, N>& x) const {
    return matrix.template cast<T>() * x;
  }
  const Mat<M, N>& H() const { return matrix; }
};

}  // namespace uavkf
