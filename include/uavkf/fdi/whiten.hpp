#pragma once
// The normalised innovation of a vector update, for the residual tests (fdi/): L⁻¹ν with
// S = LLᵀ, N(0, I) without fault, its squared norm the NIS. A sequential (row by row) update's
// νᵢ/σᵢ are that already.
#include <Eigen/Cholesky>

#include "uavkf/core/update_report.hpp"

namespace uavkf::fdi {

/// False when S is not positive definite or ν not finite (`out` untouched).
template <int M>
[[nodiscard]] bool whiten(const UpdateReport<M>& report, Vec<M>& out) {
  if (!report.innovation.allFinite() || !report.S.allFinite()) return false;
  const Eigen::LLT<Mat<M, M>> llt(report.S);
  if (llt.info() != Eigen::Success) return false;
  out = llt.matrixL().solve(report.innovation);
  return out.allFinite();
}

}  // namespace uavkf::fdi
