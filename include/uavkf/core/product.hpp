#pragma once
// Composite states: the Cartesian product of manifolds, e.g. Product<Quaterniond, Vec<3>>
// for attitude + gyro bias. The tangent is the concatenation of the parts' tangents, so
// boxplus/boxminus act part by part (Hertzberg et al. 2013, sec. 3.5).
#include <array>
#include <cstddef>
#include <tuple>
#include <utility>

#include "uavkf/core/manifold.hpp"

namespace uavkf {

template <ManifoldState... Parts>
struct Product {
  static_assert(((Manifold<Parts>::kDof != Dynamic) && ...), "Product states need fixed-size parts");
  std::tuple<Parts...> parts;

  Product() = default;
  explicit Product(Parts... p) : parts(std::move(p)...) {}

  template <std::size_t I>
  auto& get() {
    return std::get<I>(parts);
  }
  template <std::size_t I>
  const auto& get() const {
    return std::get<I>(parts);
  }

  static constexpr int kDof = (Manifold<Parts>::kDof + ...);
  // Offset of part I inside the tangent vector: slice with `d.segment<dof_i>(offset<I>)`.
  template <std::size_t I>
  static constexpr int offset = [] {
    constexpr std::array<int, sizeof...(Parts)> dofs{Manifold<Parts>::kDof...};
    int o = 0;
    for (std::size_t k = 0; k < I; ++k) o += dofs[k];
    return o;
  }();
};

template <ManifoldState... Parts>
struct Manifold<Product<Parts...>> {
  using X = Product<Parts...>;
  static constexpr int kDof = X::kDof;
  static constexpr bool kEuclidean = (Manifold<Parts>::kEuclidean && ...);
  using Tangent = Vec<kDof>;
  static int dof(const X&) { return kDof; }

  static X boxplus(const X& x, const Tangent& d) {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return X(Manifold<Parts>::boxplus(x.template get<I>(),
                                        d.template segment<Manifold<Parts>::kDof>(X::template offset<I>))...);
    }
    (std::index_sequence_for<Parts...>{});
  }

  static Tangent boxminus(const X& a, const X& b) {
    Tangent d;
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      ((d.template segment<Manifold<Parts>::kDof>(X::template offset<I>) =
            Manifold<Parts>::boxminus(a.template get<I>(), b.template get<I>())),
       ...);
    }
    (std::index_sequence_for<Parts...>{});
    return d;
  }
};

}  // namespace uavkf
