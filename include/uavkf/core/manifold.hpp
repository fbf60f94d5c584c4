#pragma once
// Manifold traits: a state type X provides boxplus / boxminus through Manifold<X>.
//
// Contract (Hertzberg et al., "Integrating generic sensor fusion algorithms with sound state
// representations through encapsulation of manifolds", Information Fusion 2013, eq. 9-12):
//   boxplus(x, 0) == x,   boxminus(boxplus(x, d), x) == d   for |d| inside the chart,
//   boxplus(y, boxminus(x, y)) == x.
// Covariances, gains and Jacobians live in the tangent space of dimension kDof.
#include <concepts>

#include "uavkf/core/types.hpp"

namespace uavkf {

template <class X>
struct Manifold;  // specialise for each state type

// Euclidean states: any fixed or dynamic column vector of doubles.
template <int N>
struct Manifold<Vec<N>> {
  static constexpr int kDof = N;
  static constexpr bool kEuclidean = true;
  using Tangent = Vec<N>;
  static int dof(const Vec<N>& x) { return static_cast<int>(x.size()); }
  static Vec<N> boxplus(const Vec<N>& x, const Tangent& d) { return x + d; }
  static Tangent boxminus(const Vec<N>& a, const Vec<N>& b) { return a - b; }
};

template <class X>
concept ManifoldState = requires(const X& x, const typename Manifold<X>::Tangent& d) {
  { Manifold<X>::kDof } -> std::convertible_to<int>;
  { Manifold<X>::dof(x) } -> std::convertible_to<int>;
  { Manifold<X>::boxplus(x, d) } -> std::same_as<X>;
  { Manifold<X>::boxminus(x, x) } -> std::same_as<typename Manifold<X>::Tangent>;
};

template <class X>
inline constexpr int kDof = Manifold<X>::kDof;
template <class X>
using TangentOf = Vec<kDof<X>>;
template <class X>
using CovOf = Mat<kDof<X>, kDof<X>>;

template <class X>
concept EuclideanState = ManifoldState<X> && requires {
  requires Manifold<X>::kEuclidean;
};

template <ManifoldState X>
X boxplus(const X& x, const TangentOf<X>& d) {
  return Manifold<X>::boxplus(x, d);
}
template <ManifoldState X>
TangentOf<X> boxminus(const X& a, const X& b) {
  return Manifold<X>::boxminus(a, b);
}
template <ManifoldState X>
int dof(const X& x) {
  return Manifold<X>::dof(x);
}

}  // namespace uavkf
