#pragma once
// Covariance numerics: symmetrisation, checked Cholesky factorisations, PSD tests and the
// rank-one Cholesky update/downdate. None of these ever returns a NaN silently: a failure is
// reported to the caller, which leaves the belief untouched.
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "uavkf/core/types.hpp"

namespace uavkf {

template <class Derived>
void symmetrize(Eigen::MatrixBase<Derived>& P) {
  P = (0.5 * (P + P.transpose())).eval();
}

// True when no entry is NaN or ±Inf. x·0 is 0 for finite x and NaN otherwise, so one
// vectorised sum replaces Eigen's element-wise allFinite() (~3x faster on a 6×6 matrix).
template <class Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return (m.array() * 0.0).sum() == 0.0;
}

// A necessary condition for a covariance, in O(n²) and without a factorisation: finite, a
// non-negative diagonal and every 2×2 principal minor non-negative (a_ij² <= a_ii a_jj). It
// refuses a negative-definite matrix or a variance of the wrong sign on every filter step at
// the cost of a comparison per entry; a matrix indefinite only over three or more dimensions
// passes (is_symmetric_psd decides fully, at an eigen-decomposition's cost).
template <class Derived>
bool may_be_covariance(const Eigen::MatrixBase<Derived>& A_in) {
  if (A_in.rows() != A_in.cols() || !all_finite(A_in)) return false;
  // Over the storage (a plain matrix is not copied by eval()): every filter step runs this,
  // and Eigen's element access with its assertions on is what the sanitized tests would time.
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
