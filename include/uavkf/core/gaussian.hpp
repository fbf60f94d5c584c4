#pragma once
// Gaussian beliefs are plain values: a mean on the manifold and a covariance in its tangent
// space. Two representations, chosen by the filter: the full covariance, or its lower
// Cholesky factor (square-root filters, Van der Merwe & Wan 2001).
#include "uavkf/core/manifold.hpp"

namespace uavkf {

template <ManifoldState X>
struct Gaussian {
  using State = X;
  X mean;
  CovOf<X> cov;
  CovOf<X> covariance() const { return cov; }
};

template <ManifoldState X>
struct SqrtGaussian {
  using State = X;
  X mean;
  CovOf<X> sqrt_cov;  ///< lower-triangular L with covariance L Lᵀ
  CovOf<X> covariance() const { return sqrt_cov * sqrt_cov.transpose(); }
};

}  // namespace uavkf
