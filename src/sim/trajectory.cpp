#include "uavkf/sim/trajectory.hpp"

#include <cmath>
#include <numbers>

namespace uavkf::sim {
namespace {

using Vec3 = Vec<3>;

Reference at(const Hover& h, double) { return {h.p_n, Vec3::Zero(), Vec3::Zero(), h.yaw_rad}; }

Reference at(const Step& s, double t) { return {t < s.t_step_s ? s.from_n : s.to_n}; }

Reference at(const Circle& c, double t) {
  const double w = 2.0 * std::numbers::pi / c.period_s;
  const double r = c.radius_m, th = w * t;
  // Counter-clockwise seen from above in NED (x north, y east): the angle decreases.
  const Vec3 p = c.center_n + Vec3{r * std::cos(th), -r * std::sin(th), 0.0};
  const Vec3 v{-r * w * std::sin(th), -r * w * std::cos(th), 0.0};
  const Vec3 a{-r * w * w * std::cos(th), r * w * w * std::sin(th), 0.0};
  return {p, v, a, c.face_forward ? std::atan2(v.y(), v.x()) : 0.0};
}

Reference at(const FigureEight& f, double t) {
  const double w = 2.0 * std::numbers::pi / f.period_s, a = f.size_m;
  const double s1 = std::sin(w * t), c1 = std::cos(w * t);
  const double s2 = std::sin(2.0 * w * t), c2 = std::cos(2.0 * w * t);
  const double wz = 2.0 * std::numbers::pi / f.vertical_period_s, h = f.vertical_amplitude_m;
  const double wy = 2.0 * std::numbers::pi / f.yaw_period_s;
  return {f.center_n + Vec3{a * s1, 0.5 * a * s2, h * std::sin(wz * t)},
          Vec3{a * w * c1, a * w * c2, h * wz * std::cos(wz * t)},
          Vec3{-a * w * w * s1, -2.0 * a * w * w * s2, -h * wz * wz * std::sin(wz * t)},
          f.yaw_amplitude_rad * std::sin(wy * t)};
}

Reference at(const Waypoints& wp, double t) {
  if (wp.points_n.empty()) return {};
  if (wp.points_n.size() == 1 || t <= 0.0) return {wp.points_n.front()};
  double t0 = 0.0;
  for (std::size_t i = 0; i + 1 < wp.points_n.size(); ++i) {
    const Vec3 d = wp.points_n[i + 1] - wp.points_n[i];
    const double length = d.norm();
    const double T = length / wp.speed_mps;
    if (T <= 0.0) continue;
    if (t < t0 + T) {
      // s(τ) = (1 − cos(π τ/T))/2 of the segment: zero speed at both ends.
      const double tau = (t - t0) / T, k = std::numbers::pi;
      const double s = 0.5 * (1.0 - std::cos(k * tau));
      const double sd = 0.5 * k / T * std::sin(k * tau);
      const double sdd = 0.5 * k * k / (T * T) * std::cos(k * tau);
      return {wp.points_n[i] + s * d, sd * d, sdd * d, 0.0};
    }
    t0 += T;
  }
  return {wp.points_n.back()};
}

}  // namespace

Reference reference_at(const Trajectory& trajectory, double t) {
  return std::visit([t](const auto& tr) { return at(tr, t); }, trajectory);
}

}  // namespace uavkf::sim
