#pragma once
// Mahony's explicit complementary filter on SO(3) with gyro-bias estimation, 6D (gyro +
// accel) and 9D (+ mag).
//
// References:
//   R. Mahony, T. Hamel, J.-M. Pflimlin, "Nonlinear complementary filters on the special
//   orthogonal group", IEEE Trans. Automatic Control 53(5):1203-1218, 2008, §V "explicit
//   complementary filter with bias correction":
//     ω_mes = Σᵢ sᵢ × ŝᵢ               (measured × estimated body directions, ŝᵢ = R̂ᵀ dᵢ)
//     q̇ = ½ q ⊗ (ω − b̂ + k_P ω_mes),   b̂̇ = −k_I ω_mes.
//   S. O. H. Madgwick, MahonyAHRS.c (x-io Technologies, 2011), the C implementation the BROAD
//   authors ran: unit weights for gravity and the magnetic reference of attitude_update.hpp,
//   first-order integration. Its integral term is −b̂.
// World frame NED, q_nb out: unlike Madgwick's normalised step this is invariant under a
// constant change of Earth frame, so it runs in NED and still gives the C code's numbers
// (tests/nav/test_broad_baselines.cpp). With k_I = 0 a bias set in the state stays as set
// (MahonyAHRS.c zeroes its integral instead).
#include <stdexcept>

#include "uavkf/nav/attitude_update.hpp"

namespace uavkf::nav {

struct MahonyParams {
  double kp = 0.5;  ///< k_P, rad/s per unit direction error: larger trusts accel/mag more.
                    ///< MahonyAHRS.c's default.
  double ki = 0.0;  ///< k_I, rad/s² per unit direction error: the bias learning rate; 0 holds
                    ///< the bias.
};

struct MahonyState {
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();  ///< body → NED
  Vec<3> gyro_bias_radps = Vec<3>::Zero();                   ///< b̂, subtracted from the gyro
};

class Mahony {
 public:
  explicit Mahony(const MahonyParams& params = {}, const MahonyState& state = {}) : params_(params) {
    set_state(state);
  }

  /// 9D update: gyro (rad/s), accel (specific force, any unit), mag (any unit), over dt_s ≥ 0
  /// (any spacing). A zero or non-finite mag falls back to 6D, a zero or non-finite accel to
  /// the gyro alone (bias held); the mag is never used without the accel.
  AttitudeUpdate update(const Vec<3>& gyro_radps, const Vec<3>& accel, const Vec<3>& mag_b, double dt_s) {
    return step(gyro_radps, accel, &mag_b, dt_s);
  }

  /// 6D update: gyro and accel only.
  AttitudeUpdate update(const Vec<3>& gyro_radps, const Vec<3>& accel, double dt_s) {
    return step(gyro_radps, accel, nullptr, dt_s);
  }

  const Eigen::Quaterniond& q_nb() const { return state_.q_nb; }
  const MahonyState& state() const { return state_; }
  const MahonyParams& params() const { return params_; }

  /// Normalises q_nb; throws std::invalid_argument for a zero or non-finite q_nb or bias.
  void set_state(const MahonyState& s) {
    const double n = s.q_nb.norm();
    if (!std::isfinite(n) || n == 0.0 || !s.gyro_bias_radps.allFinite())
      throw std::invalid_argument("Mahony: q_nb must be finite and non-zero, the bias finite");
    state_ = {s.q_nb.normalized(), s.gyro_bias_radps};
  }

 private:
  AttitudeUpdate step(const Vec<3>& gyro, const Vec<3>& accel, const Vec<3>* mag, double dt) {
    AttitudeUpdate r;
    if (!gyro.allFinite() || !std::isfinite(dt) || dt < 0.0) return r;
    const Eigen::Quaterniond& q = state_.q_nb;
    Vec<3> bias = state_.gyro_bias_radps;
    Vec<3> omega = gyro - bias;
    Vec<3> a, m;
    r.accel_used = detail::direction(accel, a);
    if (r.accel_used) {
      // At rest the accelerometer points up: −z in NED.
      Vec<3> e = a.cross(q.conjugate() * Vec<3>(0.0, 0.0, -1.0));
      r.mag_used = mag != nullptr && detail::direction(*mag, m);
      if (r.mag_used) e += m.cross(q.conjugate() * detail::magnetic_reference(q, m));
      bias -= params_.ki * dt * e;
      omega = gyro - bias + params_.kp * e;
    }
    Eigen::Quaterniond next = q;
    if (!detail::integrate(next, detail::quaternion_rate(q, omega), dt))
      return {Status::NumericalFailure, false, false};
    state_ = {next, bias};
    r.status = Status::Accepted;
    return r;
  }

  MahonyParams params_;
  MahonyState state_;
};

}  // namespace uavkf::nav
