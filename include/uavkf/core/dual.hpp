#pragma once
// Dual numbers for forward-mode automatic differentiation: Eigen's AutoDiffScalar with a
// fixed-size derivative vector, so nothing is allocated for fixed N, and the maths functions
// whose Eigen overloads would allocate.
#include <cmath>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "uavkf/core/types.hpp"

namespace uavkf {

template <int N>
using Dual = Eigen::AutoDiffScalar<Vec<N>>;

/// atan2 for plain and dual numbers. Eigen's AutoDiffScalar atan2 returns Dynamic-size
/// derivatives, a heap allocation per call; this keeps them fixed-size. Models call
/// uavkf::atan2 (not std::atan2) so that both scalars resolve here.
inline double atan2(double y, double x) { return std::atan2(y, x); }
template <int N>
Dual<N> atan2(const Dual<N>& y, const Dual<N>& x) {
  const double squared_hypot = y.value() * y.value() + x.value() * x.value();
  return Dual<N>(std::atan2(y.value(), x.value()),
                 (y.derivatives() * x.value() - y.value() * x.derivatives()) / squared_hypot);
}

}  // namespace uavkf
