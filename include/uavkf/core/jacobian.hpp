#pragma once
// Jacobians without writing them: forward-mode automatic differentiation (Eigen's
// AutoDiffScalar, fixed-size derivative vectors so nothing is allocated for fixed N), and
// central finite differences on manifolds for tests and for models that are neither analytic
// nor templated on the scalar.
#include <cmath>
#include <utility>

#include "uavkf/core/dual.hpp"
#include "uavkf/core/manifold.hpp"

namespace uavkf {

// Value and Jacobian of y = f(x) for a callable templated on the scalar type (Euclidean x).
// Returns {y, J_y_x}.
template <int N, class F>
auto autodiff_jacobian(const F& f, const Vec<N>& x) {
  using AD = Dual<N>;
  const int n = static_cast<int>(x.size());
  VecT<AD, N> xa(n);
  for (int i = 0; i < n; ++i) xa(i) = AD(x(i), n, i);
  const auto ya = f(xa);
  constexpr int M = std::decay_t<decltype(ya)>::RowsAtCompileTime;
  const auto m = ya.size();
  std::pair<Vec<M>, Mat<M, N>> out;
  out.first.resize(m);
  out.second.resize(m, n);
  for (Eigen::Index i = 0; i < m; ++i) {
    out.first(i) = ya(i).value();
    // A component that does not depend on x carries an empty derivative (dynamic sizes).
    if (ya(i).derivatives().size() == n)
      out.second.row(i) = ya(i).derivatives().transpose();
    else
      out.second.row(i).setZero();
  }
  return out;
}

// Central differences on the manifold: column i of J is
// (f(x ⊞ h e_i) ⊟ f(x ⊞ -h e_i)) / 2h, where ⊟ is the output's boxminus. Truncation error is
// O(h²) and rounding O(eps/h); h = 1e-6 balances them near unit scale (~1e-10 accuracy).
template <ManifoldState X, class F>
auto numeric_jacobian(const F& f, const X& x, double h = 1e-6) {
  using Y = std::decay_t<decltype(f(x))>;
  constexpr int N = kDof<X>;
  constexpr int M = kDof<Y>;
  const int n = dof(x);
  const Y y0 = f(x);
  Mat<M, N> J(dof(y0), n);
  TangentOf<X> d = TangentOf<X>::Zero(n);
  for (int i = 0; i < n; ++i) {
    d(i) = h;
    const Y yp = f(boxplus(x, d));
    d(i) = -h;
    const Y ym = f(boxplus(x, d));
    d(i) = 0.0;
    J.col(i) = boxminus(yp, ym) / (2.0 * h);
  }
  return J;
}

}  // namespace uavkf
