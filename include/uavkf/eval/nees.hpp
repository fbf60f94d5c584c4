#pragma once
// The normalised estimation error squared (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4.2):
//
//   ε = eᵀ P⁻¹ e,   e = x ⊟ x̂ in the tangent space (either sign), P the filter's covariance,
//
// chi-square(n) distributed, n = dim e, when the filter is consistent. The NIS is the same
// statistic of an innovation; a filter update leaves it in UpdateReport::nis.
#include <limits>

#include <Eigen/Cholesky>

#include "uavkf/core/numerics.hpp"

namespace uavkf::eval {

/// eᵀ P⁻¹ e by a checked Cholesky solve (never P⁻¹); NaN when P is not finite and positive
/// definite (a covariance failure, not a number).
template <class DerivedE, class DerivedP>
[[nodiscard]] double nees(const Eigen::MatrixBase<DerivedE>& e, const Eigen::MatrixBase<DerivedP>& P) {
  using Cov = typename DerivedP::PlainObject;
  const typename DerivedE::PlainObject error = e;
  const Cov cov = P;
  Eigen::LLT<Cov> llt;
  if (!factor_llt(cov, llt)) return std::numeric_limits<double>::quiet_NaN();
  return error.dot(llt.solve(error));
}

}  // namespace uavkf::eval
