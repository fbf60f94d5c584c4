#pragma once
// What process and measurement models provide, as concepts (STYLE.md 1), and the single place
// where a model's Jacobian is obtained: analytic if the model fills `J_out_in` itself,
// automatic if its operator() is templated on the scalar, finite differences otherwise.
//
//   process model f:      using State;  State operator()(const State& x, double dt) const;
//                         CovOf<State> Q(double dt) const;                 (tangent space)
//     optional analytic:  State operator()(const State&, double dt, CovOf<State>* J_fx) const;
//     linear (for Kf):    CovOf<State> F(double dt) const;
//   measurement model h:  static constexpr int kDim (or Dynamic with int dim() const);
//                         Vec<kDim> operator()(const State& x) const;
//     optional analytic:  Vec<kDim> operator()(const State&, Mat<kDim, N>* J_zx) const;
//     linear (for Kf):    Mat<kDim, N> H() const;
//     optional residual:  static Vec<kDim> residual(const Vec<kDim>& a, const Vec<kDim>& b)
//                         (a ⊟ b in measurement space, e.g. wrapping an angle to (-pi, pi]).
#include <concepts>

#include "uavkf/core/jacobian.hpp"
#include "uavkf/core/manifold.hpp"

namespace uavkf {

template <class Fm>
concept ProcessModel = ManifoldState<typename Fm::State> &&
    requires(const Fm& f, const typename Fm::State& x, double dt) {
  { f(x, dt) } -> std::convertible_to<typename Fm::State>;
  { f.Q(dt) } -> std::convertible_to<CovOf<typename Fm::State>>;
};

template <class Fm>
concept LinearProcessModel = ProcessModel<Fm> && EuclideanState<typename Fm::State> &&
    requires(const Fm& f, double dt) {
  { f.F(dt) } -> std::convertible_to<CovOf<typename Fm::State>>;
};

template <class Hm, class X>
using MeasVec = Vec<Hm::kDim>;
template <class Hm, class X>
using MeasCov = Mat<Hm::kDim, Hm::kDim>;
template <class Hm, class X>
using MeasJac = Mat<Hm::kDim, kDof<X>>;
template <class Hm, class X>
using CrossCov = Mat<kDof<X>, Hm::kDim>;

template <class Hm, class X>
concept MeasurementModel = ManifoldState<X> && requires(const Hm& h, const X& x) {
  { Hm::kDim } -> std::convertible_to<int>;
  { h(x) } -> std::convertible_to<MeasVec<Hm, X>>;
};

template <class Hm, class X>
concept LinearMeasurementModel = MeasurementModel<Hm, X> && EuclideanState<X> && requires(const Hm& h) {
  { h.H() } -> std::convertible_to<MeasJac<Hm, X>>;
};

template <class Hm, class X>
int measurement_dim(const Hm& h) {
  if constexpr (Hm::kDim == Dynamic) {
    return h.dim();
  } else {
    return Hm::kDim;
  }
}

// a ⊟ b in measurement space: the model's residual if it has one, else a - b.
template <class Hm, int M>
Vec<M> measurement_residual(const Vec<M>& a, const Vec<M>& b) {
  if constexpr (requires { Hm::residual(a, b); }) {
    return Hm::residual(a, b);
  } else {
    return a - b;
  }
}

// z = h(x) and J_zx = ∂(h(x ⊞ δ))/∂δ at δ = 0.
template <class Hm, ManifoldState X>
MeasVec<Hm, X> measure_with_jacobian(const Hm& h, const X& x, MeasJac<Hm, X>& J_zx) {
  if constexpr (requires { h(x, &J_zx); }) {
    return h(x, &J_zx);
  } else if constexpr (EuclideanState<X> && requires(const VecT<Dual<kDof<X>>, kDof<X>>& xa) { h(xa); }) {
    auto [z, J] = autodiff_jacobian([&h](const auto& xa) { return h(xa); }, x);
    J_zx = J;
    return z;
  } else {
    J_zx = numeric_jacobian([&h](const X& xx) { return MeasVec<Hm, X>(h(xx)); }, x);
    return h(x);
  }
}

// x' = f(x, dt) and J_fx = ∂(f(x ⊞ δ) ⊟ f(x))/∂δ at δ = 0.
template <ProcessModel Fm>
typename Fm::State propagate_with_jacobian(const Fm& f, const typename Fm::State& x, double dt,
                                           CovOf<typename Fm::State>& J_fx) {
  using X = typename Fm::State;
  if constexpr (requires { f(x, dt, &J_fx); }) {
    return f(x, dt, &J_fx);
  } else if constexpr (EuclideanState<X> && requires(const VecT<Dual<kDof<X>>, kDof<X>>& xa) { f(xa, dt); }) {
    auto [y, J] = autodiff_jacobian([&f, dt](const auto& xa) { return f(xa, dt); }, x);
    J_fx = J;
    return y;
  } else {
    J_fx = numeric_jacobian([&f, dt](const X& xx) { return X(f(xx, dt)); }, x);
    return f(x, dt);
  }
}

}  // namespace uavkf
