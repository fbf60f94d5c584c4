#pragma once
// The discrete algebraic Riccati equation of the infinite-horizon LQR,
//
//   P = Aᵀ P A − Aᵀ P B (R + Bᵀ P B)⁻¹ Bᵀ P A + Q,    K = (R + Bᵀ P B)⁻¹ Bᵀ P A,
//
// (u = −K x minimises Σ xᵀQx + uᵀRu for x' = A x + B u), solved by the structure-preserving
// doubling algorithm (Chu, Fan & Lin 2005, "A structure-preserving doubling algorithm for
// continuous-time algebraic Riccati equations", and its discrete form, SDA-1, in Chu, Fan,
// Lin & Wang 2004, J. Phys. A 37(43)):
//
//   A₀ = A, G₀ = B R⁻¹ Bᵀ, H₀ = Q;   W = I + G_k H_k,
//   A_{k+1} = A_k W⁻¹ A_k,  G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ,  H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k,
//
// H_k → P quadratically: each step doubles the horizon (2^k steps of the Riccati recursion
// after k), so a plant sampled at 1 kHz whose closed loop settles in seconds needs 16 (the hover LQR's 15
// states, tested) steps where the fixed-point iteration needs thousands. (A, B) stabilisable and (A, Q^½)
// detectable give the unique stabilising P. The Kalman filter's predicted covariance solves
// the same equation with (Fᵀ, Hᵀ, Q, R) — the duality the tests check.
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "uavkf/core/status.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf::control {

template <int N, int M>
struct DareSolution {
  Status status = Status::NumericalFailure;  ///< Accepted, InvalidInput, NumericalFailure (no convergence)
  Mat<N, N> P = Mat<N, N>::Constant(NAN);    ///< the stabilising solution
  Mat<M, N> K = Mat<M, N>::Constant(NAN);    ///< the LQR gain, u = −K x
  int iterations = 0;
};

/// Solves the DARE for (A, B, Q, R): Q symmetric positive semi-definite, R symmetric positive
/// definite. InvalidInput for non-finite or asymmetric input or R not positive definite;
/// NumericalFailure when W is singular or the doubling has not converged (largest change of
/// H below `tolerance` times its largest element) in max_iterations (no stabilising solution).
template <int N, int M>
DareSolution<N, M> solve_dare(const Mat<N, N>& A, const Mat<N, M>& B, const Mat<N, N>& Q, const Mat<M, M>& R,
                              double tolerance = 1e-13, int max_iterations = 64) {
  DareSolution<N, M> out;
  out.status = Status::InvalidInput;
  const auto symmetric = [](const auto& S) {
    return (S - S.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + S.cwiseAbs().maxCoeff());
  };
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite() || !symmetric(Q) || !symmetric(R))
    return out;
  const Eigen::LLT<Mat<M, M>> R_llt(R);
  if (R_llt.info() != Eigen::Success) return out;
  out.status = Status::NumericalFailure;
  Mat<N, N> Ak = A, G = B * R_llt.solve(B.transpose()), H = Q;
  const Mat<N, N> I = Mat<N, N>::Identity();
  for (int k = 1; k <= max_iterations; ++k) {
    const Eigen::PartialPivLU<Mat<N, N>> W(I + G * H);
    if (!(std::abs(W.determinant()) > 0.0)) return out;
    const Mat<N, N> WiA = W.solve(Ak);  // W⁻¹ A_k
    const Mat<N, N> WiG = W.solve(G);   // W⁻¹ G_k
    const Mat<N, N> H_next = H + Ak.transpose() * H * WiA;
    G = G + Ak * WiG * Ak.transpose();
    Ak = Ak * WiA;
    G = 0.5 * (G + G.transpose());
    const Mat<N, N> H_sym = 0.5 * (H_next + H_next.transpose());
    // Max-abs norms: a diverging doubling must not overflow a 2-norm into inf ≤ inf.
    const double change = (H_sym - H).cwiseAbs().maxCoeff(), scale = H_sym.cwiseAbs().maxCoeff();
    H = H_sym;
    out.iterations = k;
    if (!H.allFinite()) return out;
    if (change <= tolerance * scale) {
      out.P = H;
      const Mat<M, M> S = R + B.transpose() * H * B;
      out.K = S.llt().solve(B.transpose() * H * A);
      out.status = out.K.allFinite() ? Status::Accepted : Status::NumericalFailure;
      return out;
    }
  }
  return out;
}

}  // namespace uavkf::control
