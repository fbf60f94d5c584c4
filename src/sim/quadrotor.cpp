#include "uavkf/sim/quadrotor.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace uavkf::sim {

QuadrotorParams quadrotor_450mm() { return {}; }

QuadrotorParams crazyflie_2_1() {
  QuadrotorParams p;
  p.mass_kg = 0.027;
  p.inertia_kgm2 = Vec3{16.571710e-6, 16.655602e-6, 29.261652e-6};
  p.arm_m = 0.046;
  p.thrust_coefficient = 2.136e-8;   // the 2.1 thrust stand (quadrotor.hpp)
  p.torque_coefficient = 2.112e-10;  // its k_Q/η with η = 1
  p.motor_time_constant_s = 0.02;
  p.rotor_speed_max_radps = 2600.0;  // ≈ 25 000 rpm
  // Förster's drag F = −K_aero (Σ ωᵢ) v_b with K_aero = diag(9.1785, 9.1785, 10.311)e-7 kg/rad:
  // in-plane it is our rotor drag; the vertical part is linearised at the hover rotor speed.
  p.rotor_drag_nspmrad = 9.1785e-7;
  const double hover_speed_sum = 4.0 * std::sqrt(p.mass_kg * p.gravity_mps2 / (4.0 * p.thrust_coefficient));
  p.linear_drag_nspm = Vec3{0.0, 0.0, 10.311e-7 * hover_speed_sum};
  return p;
}

QuadrotorDynamics::QuadrotorDynamics(QuadrotorParams params) : params_(std::move(params)) {
  if (!(params_.mass_kg > 0.0) || !(params_.inertia_kgm2.array() > 0.0).all() || !(params_.arm_m > 0.0) ||
      !(params_.thrust_coefficient > 0.0) || !(params_.motor_time_constant_s > 0.0) ||
      !(params_.rotor_speed_max_radps > params_.rotor_speed_min_radps))
    throw std::invalid_argument(
        "quadrotor parameters: masses, inertias, arm, k_T, motor time "
        "constant must be > 0 and the rotor speed range non-empty");
  const double a = params_.arm_m / std::sqrt(2.0);
  rotor_b_ = {Vec3{a, a, 0.0}, Vec3{-a, -a, 0.0}, Vec3{a, -a, 0.0}, Vec3{-a, a, 0.0}};
}

Vec3 QuadrotorDynamics::rotor_position_b(int i) const { return rotor_b_[i]; }
double QuadrotorDynamics::spin_sign(int i) const { return i < 2 ? 1.0 : -1.0; }

double QuadrotorDynamics::hover_rotor_speed() const {
  return std::sqrt(params_.mass_kg * params_.gravity_mps2 / (4.0 * params_.thrust_coefficient));
}

double QuadrotorDynamics::momentum_drag_per_s() const {
  return (params_.linear_drag_nspm.x() + params_.rotor_drag_nspmrad * 4.0 * hover_rotor_speed()) /
         params_.mass_kg;
}

Wrench QuadrotorDynamics::wrench(const QuadrotorState& x, const Vec3& wind_n) const {
  const QuadrotorParams& p = params_;
  const Vec3 v_rel_b = x.q_nb.conjugate() * (x.v_n - wind_n);
  Wrench w{Vec3::Zero(), Vec3::Zero()};
  double speed_sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double omega2 = x.rotor_effectiveness(i) * x.rotor_speed_radps(i) * x.rotor_speed_radps(i);
    const Vec3 thrust{0.0, 0.0, -p.thrust_coefficient * omega2};
    w.force_b += thrust;
    w.torque_b += rotor_b_[i].cross(thrust);
    w.torque_b.z() += spin_sign(i) * p.torque_coefficient * omega2;
    speed_sum += std::abs(x.rotor_speed_radps(i));
  }
  w.force_b -= p.linear_drag_nspm.cwiseProduct(v_rel_b);
  w.force_b -= p.rotor_drag_nspmrad * speed_sum * Vec3{v_rel_b.x(), v_rel_b.y(), 0.0};
  return w;
}

Vec<17> pack(const QuadrotorState& x) {
  Vec<17> s;
  s << x.p_n, x.v_n, x.q_nb.w(), x.q_nb.x(), x.q_nb.y(), x.q_nb.z(), x.omega_b, x.rotor_speed_radps;
  return s;
}

QuadrotorState unpack(const Vec<17>& s) {
  QuadrotorState x;
  x.p_n = s.segment<3>(0);
  x.v_n = s.segment<3>(3);
  x.q_nb = Eigen::Quaterniond(s(6), s(7), s(8), s(9));  // not normalised here
  x.omega_b = s.segment<3>(10);
  x.rotor_speed_radps = s.segment<4>(13);
  return x;  // rotor_effectiveness is not integrated: step() carries it over
}

QuadrotorDynamics::Packed QuadrotorDynamics::derivative(const Packed& s, const Vec4& command,
                                                        const Vec3& wind_n, const Vec4& effectiveness) const {
  const QuadrotorParams& p = params_;
  QuadrotorState x = unpack(s);
  x.rotor_effectiveness = effectiveness;
  // Forces use the normalised attitude; q̇ uses the raw q so RK4 stays a smooth ODE.
  QuadrotorState xn = x;
  xn.q_nb.normalize();
  const Wrench w = wrench(xn, wind_n);
  Packed d;
  d.segment<3>(0) = x.v_n;
  d.segment<3>(3) = Vec3{0.0, 0.0, p.gravity_mps2} + (xn.q_nb * w.force_b) / p.mass_kg;
  const Eigen::Quaterniond omega_q(0.0, x.omega_b.x(), x.omega_b.y(), x.omega_b.z());
  const Eigen::Quaterniond q_dot = x.q_nb * omega_q;
  d.segment<4>(6) = 0.5 * Vec4{q_dot.w(), q_dot.x(), q_dot.y(), q_dot.z()};
  const Vec3 J = p.inertia_kgm2;
  const Vec3 Jw = J.cwiseProduct(x.omega_b);
  d.segment<3>(10) = (w.torque_b - x.omega_b.cross(Jw)).cwiseQuotient(J);
  const Vec4 target = command.cwiseMax(p.rotor_speed_min_radps).cwiseMin(p.rotor_speed_max_radps);
  d.segment<4>(13) = (target - x.rotor_speed_radps) / p.motor_time_constant_s;
  return d;
}

QuadrotorState QuadrotorDynamics::step(const QuadrotorState& x, const Vec4& rotor_command_radps,
                                       const Vec3& wind_n, double dt) const {
  const Packed s = pack(x);
  const Vec4& e = x.rotor_effectiveness;
  const Packed k1 = derivative(s, rotor_command_radps, wind_n, e);
  const Packed k2 = derivative(s + 0.5 * dt * k1, rotor_command_radps, wind_n, e);
  const Packed k3 = derivative(s + 0.5 * dt * k2, rotor_command_radps, wind_n, e);
  const Packed k4 = derivative(s + dt * k3, rotor_command_radps, wind_n, e);
  QuadrotorState out = unpack(s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
  out.q_nb.normalize();
  out.rotor_effectiveness = x.rotor_effectiveness;
  return out;
}

}  // namespace uavkf::sim
