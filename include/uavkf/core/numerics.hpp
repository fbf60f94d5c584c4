#pragma once
// Covariance numerics: symmetrisation, checked Cholesky factorisations, PSD tests and the
// rank-one Cholesky update/downdate. None of these ever returns a NaN silently: a failure is
// reported to the caller, which leaves the belief untouched.
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "uavkf/core/types.hpp"

namespace uavkf {

// P ← (P + Pᵀ)/2, in place (no temporary): the mean of each off-diagonal pair.
template <class Derived>
UAVKF_INLINE void symmetrize(Eigen::MatrixBase<Derived>& P) {
  for (Eigen::Index j = 0; j < P.cols(); ++j)
    for (Eigen::Index i = j + 1; i < P.rows(); ++i) P(i, j) = P(j, i) = 0.5 * (P(i, j) + P(j, i));
}

// True when no entry is NaN or ±Inf. x·0 is 0 for finite x and NaN otherwise, so one
// vectorised sum replaces Eigen's element-wise allFinite() (~3x faster on a 6×6 matrix).
template <class Derived>
UAVKF_INLINE bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return (m.array() * 0.0).sum() == 0.0;
}

// A necessary condition for a covariance, in O(n²) and without a factorisation: finite, a
// non-negative diagonal and every 2×2 principal minor non-negative (a_ij² <= a_ii a_jj). It
// refuses a negative-definite matrix or a variance of the wrong sign at the cost of a
// comparison per entry; a matrix indefinite only over three or more dimensions passes
// (is_symmetric_psd decides fully, at an eigen-decomposition's cost).
template <class Derived>
UAVKF_INLINE bool may_be_covariance(const Eigen::MatrixBase<Derived>& A_in) {
  if (A_in.rows() != A_in.cols() || !all_finite(A_in)) return false;
  // Over the storage (a plain matrix is not copied by eval()): Eigen's element access with
  // its assertions on is what the sanitized tests would time. Measured against one
  // vectorised comparison of whole arrays, this loop with early exits is as fast or faster.
  const auto& A = A_in.derived().eval();
  const double* a = A.data();
  const Eigen::Index n = A.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    const double ajj = a[j * n + j];
    if (ajj < 0.0) return false;
    // |a_ij| <= sqrt(a_ii a_jj), with a relative margin for rounding (a correlation of 1 + 1e-9).
    for (Eigen::Index i = 0; i < j; ++i)
      if (a[j * n + i] * a[j * n + i] > a[i * n + i] * ajj * (1.0 + 1e-9) + 1e-300) return false;
  }
  return true;
}

// S = L D Lᵀ (L unit lower-triangular, D diagonal) for the innovation covariance of every
// update, with what the correction needs of it: D⁻¹ and D^-½. The pivots form a chain of
// divisions only; the square roots of D⁻¹, independent of each other, come after it, where a
// Cholesky factor puts a square root and a division on the chain at every pivot. Written by
// hand: Eigen's LLT and its
// triangular solve run dynamic-size column loops (and, for a matrix right-hand side, the
// blocked kernel's panel packing) even on a fixed 3×3; the factor and the whitening of a
// 6-column right-hand side here take 1/2.1–1/2.8 of their time at m = 1..6 (-O3, measured
// beside them).
template <int M>
struct LdltFactor {
  Mat<M, M> L;        ///< unit lower-triangular; only the strict lower triangle is stored
  Vec<M> inv_d;       ///< D⁻¹
  Vec<M> inv_sqrt_d;  ///< D^-½
};

// False (f partly written) unless A (its lower triangle is read) is numerically positive
// definite and finite: every pivot must be a normal positive number, and a NaN or infinite
// entry reaches a pivot.
template <int M>
UAVKF_INLINE bool ldlt_factor(const Mat<M, M>& A, LdltFactor<M>& f) {
  const Eigen::Index m = A.rows();
  f.L.resize(m, m);
  f.inv_d.resize(m);
  Vec<M> D;
  D.resize(m);
  for (Eigen::Index j = 0; j < m; ++j) {
    double d = A(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= f.L(j, k) * f.L(j, k) * D(k);
    // A normal, finite pivot: a subnormal one would make D⁻¹ infinite.
    if (!(d >= std::numeric_limits<double>::min() && d <= std::numeric_limits<double>::max())) return false;
    D(j) = d;
    f.inv_d(j) = 1.0 / d;
    for (Eigen::Index i = j + 1; i < m; ++i) {
      double v = A(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= f.L(i, k) * f.L(j, k) * D(k);
      f.L(i, j) = v * f.inv_d(j);
    }
  }
  f.inv_sqrt_d = f.inv_d.cwiseSqrt();
  return true;
}

// B ← L⁻¹ B for the unit lower L of a factor (forward substitution, row by row; see above).
template <int M, class MatB>
UAVKF_INLINE void unit_forward_substitute(const LdltFactor<M>& f, MatB& B) {
  for (Eigen::Index i = 1; i < B.rows(); ++i)
    for (Eigen::Index k = 0; k < i; ++k) B.row(i) -= f.L(i, k) * B.row(k);
}

// B ← D^-½ L⁻¹ B: the whitening by S's factor (S = G Gᵀ with G = L D^½), so that
// ‖whitened ν‖² = νᵀ S⁻¹ ν and Wᵀ W = C S⁻¹ Cᵀ for W = whitened Cᵀ.
template <int M, class MatB>
UAVKF_INLINE void whiten(const LdltFactor<M>& f, MatB& B) {
  unit_forward_substitute(f, B);
  B = f.inv_sqrt_d.asDiagonal() * B;
}

// S⁻¹ B = L⁻ᵀ D⁻¹ L⁻¹ B.
template <int M, class MatB>
typename MatB::PlainObject ldlt_solve(const LdltFactor<M>& f, const MatB& B) {
  typename MatB::PlainObject X = B;
  unit_forward_substitute(f, X);
  X = f.inv_d.asDiagonal() * X;
  for (Eigen::Index i = X.rows() - 2; i >= 0; --i)
    for (Eigen::Index k = i + 1; k < X.rows(); ++k) X.row(i) -= f.L(k, i) * X.row(k);
  return X;
}

// The lower Cholesky factor L of a symmetric A = L Lᵀ (reading A's lower triangle; L's strict
// upper triangle is zero); false (L partly written) unless A is numerically positive definite
// and finite: every pivot must be positive and finite, and a NaN or an infinite entry reaches
// a pivot. Written by hand for the sigma points of every UKF step: Eigen's LLT runs its
// dynamic-size column loop even on a fixed 6×6, 1.7–2.3× the time of this loop at n = 4..16.
// Not derived from ldlt_factor: G = L D^½ from it (one more product per inner term, and the
// scaling) measured 1.1–1.9× this loop's time at n = 4..16.
template <class MatA, class MatL>
UAVKF_INLINE bool cholesky_lower(const MatA& A, MatL& L) {
  const Eigen::Index n = A.rows();
  L.setZero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = A(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0.0 && d <= std::numeric_limits<double>::max())) return false;
    const double ljj = std::sqrt(d);
    const double inv_ljj = 1.0 / ljj;
    L(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = A(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v * inv_ljj;
    }
  }
  return true;
}

// Checked LLT: true only when A is finite, numerically positive definite and the factor is
// finite. Eigen's LLT alone may report success on a matrix holding NaN.
template <class M>
bool factor_llt(const M& A, Eigen::LLT<M>& llt) {
  if (!all_finite(A)) return false;
  llt.compute(A);
  if (llt.info() != Eigen::Success) return false;
  const auto& L = llt.matrixLLT();
  return all_finite(L) && (L.diagonal().array() > 0.0).all();
}

// Checked LDLT (robust pivoting for PSD matrices): success when D >= -tol * max|D|.
template <class M>
bool factor_ldlt(const M& A, Eigen::LDLT<M>& ldlt, double tol = 1e-12) {
  if (!all_finite(A)) return false;
  ldlt.compute(A);
  if (ldlt.info() != Eigen::Success) return false;
  const auto d = ldlt.vectorD();
  const double scale = d.cwiseAbs().maxCoeff();
  return all_finite(d) && (d.array() >= -tol * (scale > 0 ? scale : 1.0)).all();
}

// A square root F with F Fᵀ = A for a symmetric PSD A (singular allowed), from the pivoted
// LDLT A = Pᵀ L D Lᵀ P: F = Pᵀ L D^½. False when A is not PSD within tolerance.
template <class M>
bool psd_sqrt(const M& A, M& F) {
  Eigen::LDLT<M> ldlt(A.rows());
  if (!factor_ldlt(A, ldlt)) return false;
  M LD = ldlt.matrixL();
  LD = LD * ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  F = ldlt.transpositionsP().transpose() * LD;
  return all_finite(F);
}

// Symmetric positive semi-definite within tolerance (relative to the largest entry), by the
// smallest eigenvalue: a pivoted LDLT reports failure on a singular PSD matrix whose zero
// pivot comes out exactly zero next to rounding-sized entries (a rank-deficient K S Kᵀ).
template <class Derived>
bool is_symmetric_psd(const Eigen::MatrixBase<Derived>& P, double tol = 1e-9) {
  using M = typename Derived::PlainObject;
  if (P.rows() != P.cols() || !all_finite(P)) return false;
  if (P.size() == 0) return true;
  const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > tol * scale) return false;
  const Eigen::SelfAdjointEigenSolver<M> eig(M(P), Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return false;
  // Relative to the largest eigenvalue (no absolute floor: a tiny P is judged at its scale).
  const double largest = eig.eigenvalues().cwiseAbs().maxCoeff();
  return eig.eigenvalues().minCoeff() >= -tol * largest;
}

// Rank-one update of a lower Cholesky factor: L Lᵀ + sign·v vᵀ = L' L'ᵀ, in place.
// Golub & Van Loan, Matrix Computations (4th ed.), sec. 6.5.4; the downdate (sign < 0) fails
// when the result would not be positive definite, and then L is left unchanged.
// Written by hand: Eigen offers this only on an LLT object (whose factor we do not own).
template <class MatL>
bool cholupdate(MatL& L, Vec<MatL::RowsAtCompileTime> v, double sign) {
  const typename MatL::PlainObject L0 = L;
  const auto n = L.rows();
  for (Eigen::Index k = 0; k < n; ++k) {
    const double Lkk = L(k, k);
    const double r2 = Lkk * Lkk + sign * v(k) * v(k);
    if (!(Lkk > 0.0) || !(r2 > 0.0) || !std::isfinite(r2)) {
      L = L0;
      return false;
    }
    const double r = std::sqrt(r2);
    const double c = r / Lkk;
    const double s = v(k) / Lkk;
    L(k, k) = r;
    for (Eigen::Index i = k + 1; i < n; ++i) {
      L(i, k) = (L(i, k) + sign * s * v(i)) / c;
      v(i) = c * v(i) - s * L(i, k);
    }
  }
  return true;
}

}  // namespace uavkf
