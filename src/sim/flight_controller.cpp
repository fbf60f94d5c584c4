#include "uavkf/sim/flight_controller.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "uavkf/core/so3.hpp"

namespace uavkf::sim {

RotorMixer::RotorMixer(const QuadrotorDynamics& vehicle)
    : max_speed_radps_(vehicle.params().rotor_speed_max_radps) {
  const QuadrotorParams& p = vehicle.params();
  for (int i = 0; i < 4; ++i) {
    const Vec3 r = vehicle.rotor_position_b(i);
    mixer_.col(i) << p.thrust_coefficient, -r.y() * p.thrust_coefficient, r.x() * p.thrust_coefficient,
        vehicle.spin_sign(i) * p.torque_coefficient;
  }
  mixer_inverse_ = mixer_.inverse();  // 4×4, constant, well conditioned for an X layout
}

bool RotorMixer::set_rotor_effectiveness(const Vec4& effectiveness) {
  if (!(effectiveness.array() >= 0.05).all() || !(effectiveness.array() <= 1.5).all()) return false;
  // (A diag(e))⁻¹ = diag(1/e) A⁻¹
  mixer_inverse_ = effectiveness.cwiseInverse().asDiagonal() * mixer_.inverse();
  return true;
}

Vec4 RotorMixer::mix(double thrust_n, const Vec3& torque_b) const {
  return mixer_inverse_ * Vec4{thrust_n, torque_b.x(), torque_b.y(), torque_b.z()};
}

Vec4 RotorMixer::speeds(double thrust_n, const Vec3& torque_b) const {
  return mix(thrust_n, torque_b).cwiseMax(0.0).cwiseSqrt().cwiseMin(max_speed_radps_);
}

PositionLoop::PositionLoop(const QuadrotorParams& model, const ControllerGains& gains)
    : model_(model), gains_(gains) {}

AttitudeTarget PositionLoop::target(const QuadrotorState& x, const Reference& ref, double dt) {
  const QuadrotorParams& p = model_;
  const ControllerGains& g = gains_;

  // Position → velocity → acceleration (PI on velocity).
  const Vec3 v_sp = ref.v_n + g.position_p.cwiseProduct(ref.p_n - x.p_n);
  const Vec3 v_err = v_sp - x.v_n;
  velocity_integral_ += v_err * dt;
  const Vec3 a_sp =
      ref.a_n + g.velocity_p.cwiseProduct(v_err) + g.velocity_i.cwiseProduct(velocity_integral_);

  // Thrust vector f = m (a − g e_z) in NED, tilt-limited: the vertical part is kept.
  Vec3 f = p.mass_kg * (a_sp - Vec3{0.0, 0.0, p.gravity_mps2});
  f.z() = std::min(f.z(), -0.1 * p.mass_kg * p.gravity_mps2);  // always some upward thrust
  const double horizontal = f.head<2>().norm(), limit = -f.z() * std::tan(g.max_tilt_rad);
  if (horizontal > limit) f.head<2>() *= limit / horizontal;

  // Desired attitude: z_b along −f, x_b toward the yaw heading (Mellinger & Kumar 2011).
  const Vec3 z_b = -f.normalized();
  const Vec3 x_c{std::cos(ref.yaw_rad), std::sin(ref.yaw_rad), 0.0};
  const Vec3 y_b = z_b.cross(x_c).normalized();
  Eigen::Matrix3d R_des;
  R_des << y_b.cross(z_b), y_b, z_b;
  const double thrust = std::max(0.0, f.dot(-x.q_nb.toRotationMatrix().col(2)));
  return {thrust, Eigen::Quaterniond(R_des)};
}

FlightController::FlightController(const QuadrotorDynamics& vehicle, ControllerGains gains)
    : model_(vehicle.params()), gains_(gains), position_(model_, gains_), mixer_(vehicle) {}

Vec4 FlightController::command(const QuadrotorState& x, const Reference& ref, double dt) {
  const ControllerGains& g = gains_;
  const AttitudeTarget target = position_.target(x, ref, dt);

  // Attitude (rotation vector of q⁻¹ q_des, body frame) → rates → angular acceleration.
  const Vec3 e_att = so3::log(Eigen::Quaterniond(x.q_nb.conjugate() * target.q_nb));
  const Vec3 rate_sp = (g.attitude_p * e_att).cwiseMax(-g.max_rate_radps).cwiseMin(g.max_rate_radps);
  const Vec3 rate_err = rate_sp - x.omega_b;
  rate_integral_ += rate_err * dt;
  const Vec3 alpha = g.rate_p.cwiseProduct(rate_err) + g.rate_i.cwiseProduct(rate_integral_);
  const Vec3 J = model_.inertia_kgm2;
  const Vec3 torque = J.cwiseProduct(alpha) + gyroscopic_torque(x.omega_b, J);
  return mixer_.speeds(target.thrust_n, torque);
}

}  // namespace uavkf::sim
