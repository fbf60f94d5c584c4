#include "uavkf/control/hover_lqr.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "uavkf/core/so3.hpp"

namespace uavkf::control {
namespace {

constexpr int kP = 0, kV = 3, kTheta = 6, kOmega = 9, kInt = 12;

}  // namespace

HoverModel hover_model(const sim::QuadrotorParams& m, double dt) {
  Mat<kLqrStates, kLqrStates> Ac = Mat<kLqrStates, kLqrStates>::Zero();
  Mat<kLqrStates, kLqrInputs> Bc = Mat<kLqrStates, kLqrInputs>::Zero();
  const double g = m.gravity_mps2;
  Ac.block<3, 3>(kP, kV).setIdentity();
  Ac(kV + 0, kTheta + 1) = -g;
  Ac(kV + 1, kTheta + 0) = g;
  Ac.block<3, 3>(kTheta, kOmega).setIdentity();
  Ac.block<3, 3>(kInt, kP).setIdentity();
  Bc(kV + 2, 0) = -1.0 / m.mass_kg;
  Bc.block<3, 3>(kOmega, 1) = m.inertia_kgm2.cwiseInverse().asDiagonal();
  // A⁵ = 0: Φ = Σ_{k≤4} (A dt)^k / k!,  Γ = Σ_{k≤4} A^k dt^{k+1} / (k+1)! B, exactly.
  HoverModel out{Mat<kLqrStates, kLqrStates>::Identity(), Mat<kLqrStates, kLqrInputs>::Zero()};
  Mat<kLqrStates, kLqrStates> power = Mat<kLqrStates, kLqrStates>::Identity();  // A^k dt^k / k!
  for (int k = 0; k <= 4; ++k) {
    out.B += power * Bc * (dt / (k + 1));
    power = power * Ac * (dt / (k + 1));
    out.A += power;
  }
  return out;
}

HoverLqrController::HoverLqrController(const sim::QuadrotorParams& model, double dt_s, HoverLqrWeights w)
    : params_(model),
      max_position_error_m_(w.max_position_error_m),
      dt_s_(dt_s),
      model_(hover_model(model, dt_s)),
      mixer_(sim::QuadrotorDynamics(model)) {
  const auto inv_sq = [](double v) { return 1.0 / (v * v); };
  Vec<kLqrStates> q;
  q << Vec3::Constant(inv_sq(w.position_m)), Vec3::Constant(inv_sq(w.velocity_mps)), inv_sq(w.tilt_rad),
      inv_sq(w.tilt_rad), inv_sq(w.yaw_rad), Vec3::Constant(inv_sq(w.rate_radps)),
      Vec3::Constant(inv_sq(w.position_integral_ms));
  const Vec4 r{inv_sq(w.thrust_n), inv_sq(w.roll_pitch_torque_nm), inv_sq(w.roll_pitch_torque_nm),
               inv_sq(w.yaw_torque_nm)};
  const Mat<kLqrStates, kLqrStates> Q = q.asDiagonal();
  const Mat<kLqrInputs, kLqrInputs> R = r.asDiagonal();
  const DareSolution<kLqrStates, kLqrInputs> s = solve_dare(model_.A, model_.B, Q, R);
  if (s.status != Status::Accepted)
    throw std::invalid_argument(
        "hover LQR: the Riccati equation has no stabilising solution for these weights");
  K_ = s.K;
}

Vec4 HoverLqrController::command(const sim::ControlInput& in) {
  const sim::QuadrotorState& x = in.state;
  const sim::Reference& ref = in.reference;
  const double g = params_.gravity_mps2;
  const Eigen::AngleAxisd heading(ref.yaw_rad, Vec3::UnitZ());
  const Eigen::Matrix3d R_nh = heading.toRotationMatrix();

  Vec3 e_p = R_nh.transpose() * (x.p_n - ref.p_n);
  if (e_p.norm() > max_position_error_m_) e_p *= max_position_error_m_ / e_p.norm();
  const Vec3 e_v = R_nh.transpose() * (x.v_n - ref.v_n);
  const Vec3 a_h = R_nh.transpose() * ref.a_n;
  const Vec3 theta = so3::log(Eigen::Quaterniond(Eigen::Quaterniond(heading).conjugate() * x.q_nb));
  const Vec3 theta_ref{a_h.y() / g, -a_h.x() / g, 0.0};
  // Anti-windup: the integral is held within ±5 m·s per axis while the rotors saturate.
  position_integral_ = (position_integral_ + e_p * dt_s_).cwiseMax(-5.0).cwiseMin(5.0);

  Vec<kLqrStates> e;
  e << e_p, e_v, theta - theta_ref, x.omega_b, position_integral_;
  const Vec4 u = -K_ * e;
  // The vertical thrust the reference needs, over the tilt's cosine (z_b · z_n), plus δT.
  const double cos_tilt = std::max(0.5, x.q_nb.toRotationMatrix()(2, 2));
  const double thrust = std::max(0.0, (params_.mass_kg * (g - a_h.z()) + u(0)) / cos_tilt);
  const Vec3 J = params_.inertia_kgm2;
  const Vec3 torque = u.tail<3>() + sim::gyroscopic_torque(x.omega_b, J);
  return mixer_.speeds(thrust, torque);
}

}  // namespace uavkf::control
