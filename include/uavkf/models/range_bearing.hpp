#pragma once
// Range and bearing from a fixed sensor to a planar target with state [px, py, vx, vy]:
//   z = [ √(dx² + dy²) (m);  atan2(dy, dx) (rad) ],  d = p − p_sensor.
// The bearing residual wraps to [−π, π], so a target crossing the ±π line is not a 2π jump.
#include <cmath>
#include <numbers>

#include "uavkf/core/dual.hpp"
#include "uavkf/core/types.hpp"

namespace uavkf {

/// Wraps an angle (rad) to [−π, π].
inline double wrap_angle(double a) {
  if (a >= -std::numbers::pi && a <= std::numbers::pi) return a;  // the common case, cheaply
  return std::remainder(a, 2.0 * std::numbers::pi);
}

struct RangeBearing {
  static constexpr int kDim = 2;
  Vec<2> sensor_position = Vec<2>::Zero();  ///< m, in the target's frame

  template <class T>
  VecT<T, 2> operator()(const VecT<T, 4>& x) const {
    using std::sqrt;
    const T dx = x(0) - sensor_position.x();
    const T dy = x(1) - sensor_position.y();
    return VecT<T, 2>(sqrt(dx * dx + dy * dy), uavkf::atan2(dy, dx));
  }
  static Vec<2> residual(const Vec<2>& a, const Vec<2>& b) {
    return Vec<2>(a(0) - b(0), wrap_angle(a(1) - b(1)));
  }
};

}  // namespace uavkf
