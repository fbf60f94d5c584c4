#pragma once
// LQR position and attitude tracking for a quadrotor linearised about hover (the survey's
// [26], Zhang et al. 2016, "EKF-based LQR tracking control of a quadrotor helicopter subject
// to uncertainties": one state-feedback law from position to torques, fed by the estimator).
//
// Error state (15), in the heading frame h of the reference yaw ψ (NED rotated by ψ about z):
//   x = [e_p, e_v, θ − θ_ref, ω, ∫e_p],   e_p = R_z(ψ)ᵀ (p − p_ref), e_v likewise,
//   θ = Log(q_ψ⁻¹ q_nb) (attitude relative to the heading frame), θ_ref = (a_y/g, −a_x/g, 0)
//   the small-angle tilt that produces the reference acceleration a = R_z(ψ)ᵀ a_ref;
// input u = [δT, τ] (thrust above m (g − a_z), body torque). About hover (T = m g, θ = 0):
//   ė_p = e_v,  ė_v = (−g θ_y, g θ_x, −δT/m),  θ̇ = ω,  ω̇ = J⁻¹ τ,  (d/dt)∫e_p = e_p.
// A is nilpotent (chains of integrators, A⁵ = 0), so the zero-order-hold discretisation at the
// physics step is exact with the series' five terms, I to A⁴dt⁴/4! (Franklin, Powell & Workman,
// Digital Control of Dynamic Systems, §4.3.3). The gain is the DARE's (dare.hpp);
// the integral states remove the steady error of wind and of a wrong mass. The applied
// command adds the gyroscopic torque ω × Jω and goes through the mixer (sim::RotorMixer).
// The model's mass and inertia are the controller's belief (nominal), not the vehicle's.
#include "uavkf/control/dare.hpp"
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/flight_controller.hpp"

namespace uavkf::control {

using sim::Vec3;
using sim::Vec4;

inline constexpr int kLqrStates = 15;
inline constexpr int kLqrInputs = 4;

/// Bryson's rule: each weight is 1 / (the largest acceptable value)².
struct HoverLqrWeights {
  double position_m = 0.15;
  double velocity_mps = 0.4;
  double tilt_rad = 0.15;
  double yaw_rad = 0.1;
  double rate_radps = 1.0;
  double position_integral_ms = 0.3;
  double thrust_n = 2.0;
  double roll_pitch_torque_nm = 0.15;
  double yaw_torque_nm = 0.05;
  /// The position error the law acts on is clamped to this norm (m): a far setpoint is flown
  /// towards at the clamp's speed instead of with torques the linearisation does not hold for.
  double max_position_error_m = 1.5;
};

/// The discrete hover model at step dt_s: x' = A x + B u.
struct HoverModel {
  Mat<kLqrStates, kLqrStates> A;
  Mat<kLqrStates, kLqrInputs> B;
};
HoverModel hover_model(const sim::QuadrotorParams& model, double dt_s);

class HoverLqrController final : public sim::Controller {
 public:
  /// Solves the DARE for the model at dt_s (the physics step it will run at: the position
  /// integral is taken at that step whatever the loop's, the gain being solved for it). Throws
  /// std::invalid_argument when it has no stabilising solution (weights not positive).
  HoverLqrController(const sim::QuadrotorParams& model, double dt_s, HoverLqrWeights weights = {});

  Vec4 command(const sim::ControlInput& in) override;
  bool set_rotor_effectiveness(const Vec4& e) override { return mixer_.set_rotor_effectiveness(e); }

  const Mat<kLqrInputs, kLqrStates>& gain() const { return K_; }
  const HoverModel& model() const { return model_; }

 private:
  const sim::QuadrotorParams params_;
  const double max_position_error_m_;
  const double dt_s_;  // the step the gain was solved for, and the integral's
  HoverModel model_;
  Mat<kLqrInputs, kLqrStates> K_;
  sim::RotorMixer mixer_;
  Vec3 position_integral_ = Vec3::Zero();
};

}  // namespace uavkf::control
