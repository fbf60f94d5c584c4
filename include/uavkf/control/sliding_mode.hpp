#pragma once
// Sliding-mode attitude control (the survey's [4]: Kwon, Lee & You 2017, "EKF based sliding
// mode control for a quadrotor attitude stabilization": the attitude estimated by an EKF, a
// variable-structure law on it), under the cascaded PID's position loop (sim::PositionLoop).
//
// Per body axis, with e = Log(q_des⁻¹ q) the attitude error and ω the body rate (the desired
// attitude moves slowly against the inner loop, so its rate is taken as zero):
//   sliding surface   s = ω + Λ e          (on s = 0: ė = −Λ e, the error decays at rate Λ)
//   law               τ = ω × Jω − J Λ ω − J K sat(s / φ)
// so that ṡ = −K sat(s/φ) for the model's J: s reaches the boundary layer |s| ≤ φ in finite
// time against any torque error below J K, then decays with rate K/φ inside it. The boundary
// layer (Slotine & Li 1991, §7.3) replaces sign(s) by the saturation: no chattering of the
// rotors at the price of a residual error of order φ/Λ under a constant disturbance.
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/flight_controller.hpp"

namespace uavkf::control {

using sim::Vec3;
using sim::Vec4;

struct SlidingModeGains {
  Vec3 surface_slope{6.0, 6.0, 3.0};    ///< Λ, 1/s
  Vec3 reaching_gain{12.0, 12.0, 4.0};  ///< K, rad/s²: the torque error (per J) the law absorbs
  Vec3 boundary_layer{0.6, 0.6, 0.6};   ///< φ, rad/s
};

class SlidingModeController final : public sim::Controller {
 public:
  /// `model`: the controller's belief of the vehicle; the position loop takes `position_gains`.
  SlidingModeController(const sim::QuadrotorParams& model, SlidingModeGains gains = {},
                        sim::ControllerGains position_gains = {});

  Vec4 command(const sim::ControlInput& in) override;
  bool set_rotor_effectiveness(const Vec4& e) override { return mixer_.set_rotor_effectiveness(e); }

  /// The law alone: the body torque for attitude q_nb, rate ω_b and a desired attitude.
  Vec3 torque(const Eigen::Quaterniond& q_nb, const Vec3& omega_b, const Eigen::Quaterniond& q_des) const;

 private:
  const sim::QuadrotorParams params_;
  const SlidingModeGains gains_;
  sim::PositionLoop position_;
  sim::RotorMixer mixer_;
};

}  // namespace uavkf::control
