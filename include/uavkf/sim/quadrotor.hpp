#pragma once
// 6-DOF quadrotor rigid body for the simulator: X configuration, four rotors with first-order
// motor dynamics, thrust k_T ω² and yaw torque k_Q ω² per rotor, linear body drag and rotor
// (induced) drag, integrated by classical RK4.
//
// Frames (STYLE.md 5): world n = NED (x north, y east, z down), body b = FRD (x forward,
// y right, z down); q_nb rotates body vectors into NED (Hamilton). Gravity is +g along z_n.
// Rotors as PX4's "Quadrotor X": 0 front-right CCW, 1 rear-left CCW, 2 front-left CW,
// 3 rear-right CW (spin seen from above). A rotor spinning CCW seen from above pushes the body
// CW seen from above, which is a positive torque about z_b (down): τ_z = +k_Q ω² for CCW.
//
// Equations (Mahony, Kumar & Corke 2012, IEEE RAM 19(3), eqs. 1–6, in NED/FRD; rotor drag
// after Faessler, Franchi & Scaramuzza 2018, IEEE RA-L 3(2), eq. 3, lumped per vehicle):
//   ṗ_n = v_n
//   v̇_n = g e_z + (1/m) R_nb (f_thrust_b + f_drag_b),
//         f_thrust_b = −Σ k_T ωᵢ² e_z,  f_drag_b = −D v_rel_b − k_rd (Σ ωᵢ) P_xy v_rel_b
//   q̇_nb = ½ q_nb ⊗ (0, ω_b)
//   J ω̇_b = τ_b − ω_b × J ω_b,  τ_b = Σ rᵢ × (−k_T ωᵢ² e_z) + Σ sᵢ k_Q ωᵢ² e_z
//   ω̇ᵢ = (clamp(ω_cmd,ᵢ) − ωᵢ) / τ_m
// with v_rel = v − wind. Rotor inertia (gyroscopic torques) is neglected. A rotor's
// effectiveness (loss-of-effectiveness faults) scales its thrust and torque.
#include <array>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"

namespace uavkf::sim {

using Vec3 = Vec<3>;
using Vec4 = Vec<4>;

/// Vehicle parameters, SI units. Presets below.
struct QuadrotorParams {
  double mass_kg = 1.5;
  Vec3 inertia_kgm2{0.029, 0.029, 0.055};  ///< principal moments about x_b, y_b, z_b
  double arm_m = 0.225;                    ///< centre to rotor axis
  double thrust_coefficient = 6.1e-6;      ///< k_T, N/(rad/s)²
  double torque_coefficient = 1.5e-7;      ///< k_Q, N·m/(rad/s)²
  double motor_time_constant_s = 0.033;    ///< τ_m of the first-order motor response
  double rotor_speed_min_radps = 0.0;
  double rotor_speed_max_radps = 1100.0;
  Vec3 linear_drag_nspm{0.10, 0.10, 0.15};  ///< D, N/(m/s), body axes
  double rotor_drag_nspmrad = 5e-5;         ///< k_rd, N/((m/s)(rad/s)), in-plane only
  double gravity_mps2 = 9.80665;
};

/// A 1.5 kg quadrotor on a 450 mm (motor-to-motor diagonal) frame: representative values
/// (F450 class: thrust-to-weight 2.0, hover at 70% of the top rotor speed), not one vehicle.
QuadrotorParams quadrotor_450mm();

/// Bitcraze Crazyflie 2.1: 27 g, 46 mm arm. The thrust coefficient and the rotor's power map
/// are identified on the Crazyflie 2.1 thrust-stand sweep (../shared/data/crazyflie_thrust_stand,
/// `uavkf identify --thrust-stand`, docs/sysid.md): k_T = 2.136e-8 N/(rad/s)² (Förster's 2.0
/// value, 2.88e-8, is 35% above it) and k_Q/η = 2.112e-10 W/(rad/s)³, taken as k_Q with η = 1
/// (the stand measures electrical power, so this k_Q is an upper bound of the aerodynamic one
/// and k_Q ω³ the motors' electrical power). The principal moments of inertia and the drag are
/// Förster (2015), "System identification of the Crazyflie 2.0 nano quadrocopter", ETH Zürich
/// (J = diag(16.57, 16.66, 29.26)e-6 kg·m², products of inertia dropped; drag K_aero =
/// diag(9.1785, 9.1785, 10.311)e-7 kg/rad times Σω). Motor time constant and top speed are
/// representative, not identified there.
QuadrotorParams crazyflie_2_1();

/// ω × Jω for principal moments J: the torque Euler's equations ask of a spinning body to keep
/// its rate (J ω̇ = τ − ω × Jω); what every attitude law feeds forward.
inline Vec3 gyroscopic_torque(const Vec3& omega_b, const Vec3& inertia_kgm2) {
  return omega_b.cross(inertia_kgm2.cwiseProduct(omega_b));
}

/// The full simulated state (truth).
struct QuadrotorState {
  Vec3 p_n = Vec3::Zero();  ///< m, NED
  Vec3 v_n = Vec3::Zero();  ///< m/s, NED
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();
  Vec3 omega_b = Vec3::Zero();              ///< rad/s, FRD
  Vec4 rotor_speed_radps = Vec4::Zero();    ///< ω of rotors 0..3
  Vec4 rotor_effectiveness = Vec4::Ones();  ///< thrust/torque scale (1: healthy)
};

/// Forces and torques at a state, for tests and sensor models (specific force).
struct Wrench {
  Vec3 force_b;   ///< thrust + drag, N, body
  Vec3 torque_b;  ///< N·m, body
};

class QuadrotorDynamics {
 public:
  explicit QuadrotorDynamics(QuadrotorParams params);

  const QuadrotorParams& params() const { return params_; }

  /// Body position of rotor i (FRD, m) and its spin sign (+1 CCW seen from above).
  Vec3 rotor_position_b(int i) const;
  double spin_sign(int i) const;

  Wrench wrench(const QuadrotorState& x, const Vec3& wind_n) const;

  /// Advances the state by dt with RK4 under constant rotor commands and wind; the quaternion
  /// is renormalised after the step.
  QuadrotorState step(const QuadrotorState& x, const Vec4& rotor_command_radps, const Vec3& wind_n,
                      double dt) const;

  /// Rotor speed at which the four rotors together carry the weight.
  double hover_rotor_speed() const;
  /// The momentum-drag coefficient at hover, μ = (D_x + k_rd Σω) / m (1/s): what a
  /// multirotor drag model (PX4's EKF2_MCOEF) sees of this vehicle.
  double momentum_drag_per_s() const;

 private:
  using Packed = Vec<17>;  // p, v, q (w x y z), ω_b, rotor speeds
  Packed derivative(const Packed& s, const Vec4& command, const Vec3& wind_n,
                    const Vec4& effectiveness) const;

  QuadrotorParams params_;
  std::array<Vec3, 4> rotor_b_;
};

Vec<17> pack(const QuadrotorState& x);
QuadrotorState unpack(const Vec<17>& s);

}  // namespace uavkf::sim
