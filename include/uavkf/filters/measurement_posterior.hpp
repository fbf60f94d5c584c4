#pragma once
// The posterior seen in measurement space, from the moments alone: for x⁺ = x + K ν with
// K = C S⁻¹ and S = Pzz + R, the predicted measurement moves by Pzz S⁻¹ ν, so
//
//   residual  z − ẑ⁺ = ν − Pzz S⁻¹ ν = R S⁻¹ ν,     Pzz⁺ = Pzz − Pzz S⁻¹ Pzz.
//
// Iterative robust and variational policies (Huber, Student-t, VB-AKF) evaluate a trial R with
// it, so they iterate without re-running the filter's moments.
#include "uavkf/core/numerics.hpp"

namespace uavkf {

template <int M>
struct MeasurementPosterior {
  Vec<M> residual;
  Mat<M, M> Pzz;
};

/// Given S's factor (S = L D Lᵀ).
template <int M>
void measurement_posterior(const Vec<M>& nu, const Mat<M, M>& Pzz, const LdltFactor<M>& S_factor,
                           MeasurementPosterior<M>& out) {
  out.residual = nu - Pzz * ldlt_solve(S_factor, nu);
  out.Pzz = Pzz - Pzz * ldlt_solve(S_factor, Pzz);
  symmetrize(out.Pzz);
}

/// Factors S = Pzz + R; false (out untouched) when S is not positive definite.
template <int M>
bool measurement_posterior(const Vec<M>& nu, const Mat<M, M>& Pzz, const Mat<M, M>& R,
                           MeasurementPosterior<M>& out) {
  Mat<M, M> S = Pzz + R;
  symmetrize(S);
  LdltFactor<M> S_factor;
  if (!ldlt_factor(S, S_factor)) return false;
  measurement_posterior<M>(nu, Pzz, S_factor, out);
  return true;
}

}  // namespace uavkf
