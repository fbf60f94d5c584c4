#pragma once
// The state of the error-state INS: x = (p_n, v_n, q_nb, b_g, b_a, b_baro) on
// R³ × R³ × SO(3) × R³ × R³ × R, body-frame attitude error q = q̂ ⊗ Exp(δθ), 16 error states
// (Solà 2017, arXiv:1711.02508, sec. 5 and 7).
//
// Optionally with the Earth's magnetic field m_n (NED), the magnetometer's body-frame bias
// m_b (hard iron) and the horizontal wind w_ne: PX4 EKF2's 24-state layout (its 23 error
// states and our barometer bias). Every INS model is written once for both layouts
// (InsStateLayout): the leading blocks sit at the same offsets.
//
// One index system: a block names its part of the Product state (x.get<kPos>(), through the
// conversion to the part index) and its span of the tangent vector and covariance
// (kPos.offset, kPos.dof).
#include <concepts>
#include <cstddef>
#include <type_traits>
#include <utility>

#include <Eigen/Geometry>

#include "uavkf/core/product.hpp"
#include "uavkf/core/so3.hpp"  // the quaternion as a manifold

namespace uavkf::nav {

using InsState = Product<Vec<3>, Vec<3>, Eigen::Quaterniond, Vec<3>, Vec<3>, Vec<1>>;
using InsMagWindState =
    Product<Vec<3>, Vec<3>, Eigen::Quaterniond, Vec<3>, Vec<3>, Vec<1>, Vec<3>, Vec<3>, Vec<2>>;
inline constexpr int kInsDof = kDof<InsState>;                ///< 16
inline constexpr int kInsMagWindDof = kDof<InsMagWindState>;  ///< 24

/// One block of the INS state: its part of the Product and its tangent span {offset, dof}.
struct InsBlock {
  std::size_t part;
  int offset;
  int dof;
  constexpr operator std::size_t() const { return part; }  // x.get<kVel>()
};

inline constexpr InsBlock kPos{0, 0, 3}, kVel{1, 3, 3}, kAtt{2, 6, 3}, kGyroBias{3, 9, 3},
    kAccelBias{4, 12, 3}, kBaroBias{5, 15, 1};
// InsMagWindState only.
inline constexpr InsBlock kEarthField{6, 16, 3}, kBodyField{7, 19, 3}, kWind{8, 22, 2};

template <class S, InsBlock B>
inline constexpr bool kBlockMatches =
    S::template offset<B.part> ==
    B.offset&& Manifold<std::remove_cvref_t<decltype(std::declval<S>().template get<B.part>())>>::kDof ==
    B.dof;
static_assert(kBlockMatches<InsState, kPos> && kBlockMatches<InsState, kVel> &&
                  kBlockMatches<InsState, kAtt> && kBlockMatches<InsState, kGyroBias> &&
                  kBlockMatches<InsState, kAccelBias> && kBlockMatches<InsState, kBaroBias> &&
                  kBlockMatches<InsMagWindState, kBaroBias> && kBlockMatches<InsMagWindState, kEarthField> &&
                  kBlockMatches<InsMagWindState, kBodyField> && kBlockMatches<InsMagWindState, kWind> &&
                  kEarthField.offset == kInsDof,
              "the blocks are the Product's parts; the optional states follow the 16 of InsState");

/// The two INS state layouts; every INS model is written for both.
template <class S>
concept InsStateLayout = std::same_as<S, InsState> || std::same_as<S, InsMagWindState>;
template <class S>
inline constexpr bool kHasMagWind = std::same_as<S, InsMagWindState>;

}  // namespace uavkf::nav
