#pragma once
// Cascaded flight controller for the simulated quadrotor: position → velocity (PI) →
// acceleration → thrust vector and attitude (geometric, Mellinger & Kumar 2011) → body rates
// (P on the attitude error) → angular acceleration (PI on the rate error, with the gyroscopic
// term fed forward) → rotor speeds through the inverse of the X mixer. NED/FRD as the vehicle.
// The position loop and the mixer are parts other attitude laws reuse (control/).
#include <Eigen/Geometry>

#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/quadrotor.hpp"
#include "uavkf/sim/trajectory.hpp"

namespace uavkf::sim {

struct ControllerGains {
  Vec3 position_p{1.2, 1.2, 1.5};  ///< 1/s: velocity setpoint per metre of position error
  Vec3 velocity_p{3.0, 3.0, 4.0};  ///< 1/s: acceleration per m/s of velocity error
  Vec3 velocity_i{1.0, 1.0, 2.0};  ///< 1/s²: integral of the velocity error (wind, mass error)
  double attitude_p = 6.0;         ///< 1/s: body rate per rad of attitude error
  Vec3 rate_p{15.0, 15.0, 8.0};    ///< 1/s: angular acceleration per rad/s of rate error
  Vec3 rate_i{5.0, 5.0, 2.0};      ///< 1/s²
  double max_tilt_rad = 0.6;       ///< limit on the commanded tilt
  double max_rate_radps = 4.0;     ///< limit on the commanded body rate
};

/// The X mixer, [T, τx, τy, τz]ᵀ = A ω² (from the wrench in quadrotor.hpp), and its inverse.
class RotorMixer {
 public:
  explicit RotorMixer(const QuadrotorDynamics& vehicle);

  /// Rotor speeds² for a total thrust (N, along −z_b) and body torque (N·m), before clamping.
  Vec4 mix(double thrust_n, const Vec3& torque_b) const;
  /// Rotor speed commands (rad/s): mix() clamped to [0, the top speed²] and square-rooted.
  Vec4 speeds(double thrust_n, const Vec3& torque_b) const;

  /// Re-allocates for rotors that have lost effectiveness (an estimate from
  /// fdi/rotor_effectiveness.hpp, handed over by fault-tolerant flight): the mixer becomes
  /// the inverse of A diag(e), so each rotor is driven to the thrust it has left. False, and
  /// the mixer unchanged, unless every eᵢ is finite and in [0.05, 1.5] (a rotor with nothing
  /// left cannot be allocated around by a quadrotor's mixer).
  bool set_rotor_effectiveness(const Vec4& effectiveness);

 private:
  Eigen::Matrix4d mixer_;
  Eigen::Matrix4d mixer_inverse_;
  double max_speed_radps_;
};

/// What the position loop asks of an attitude law.
struct AttitudeTarget {
  double thrust_n;          ///< along −z_b of the current attitude
  Eigen::Quaterniond q_nb;  ///< the desired attitude
};

/// Position → velocity (P) → acceleration (PI on velocity, reference acceleration fed forward)
/// → thrust vector f = m (a − g e_z), tilt-limited → the desired attitude with z_b along −f and
/// x_b toward the reference yaw (Mellinger & Kumar 2011).
class PositionLoop {
 public:
  PositionLoop(const QuadrotorParams& model, const ControllerGains& gains);
  AttitudeTarget target(const QuadrotorState& x, const Reference& ref, double dt);

 private:
  const QuadrotorParams model_;
  const ControllerGains gains_;
  Vec3 velocity_integral_ = Vec3::Zero();
};

class FlightController final : public Controller {
 public:
  /// `vehicle` is the controller's model of the vehicle (the simulated one, or a nominal one
  /// with mass and inertia errors); the controller keeps a copy.
  FlightController(const QuadrotorDynamics& vehicle, ControllerGains gains = {});

  /// Rotor speed commands (rad/s) that drive `x` toward `ref`; dt integrates the PI terms.
  Vec4 command(const QuadrotorState& x, const Reference& ref, double dt);
  Vec4 command(const ControlInput& in) override { return command(in.state, in.reference, in.dt_s); }

  /// Rotor speeds² for a thrust and torque: RotorMixer::mix.
  Vec4 mix(double thrust_n, const Vec3& torque_b) const { return mixer_.mix(thrust_n, torque_b); }
  bool set_rotor_effectiveness(const Vec4& effectiveness) override {
    return mixer_.set_rotor_effectiveness(effectiveness);
  }

 private:
  const QuadrotorParams model_;
  const ControllerGains gains_;
  PositionLoop position_;
  RotorMixer mixer_;
  Vec3 rate_integral_ = Vec3::Zero();
};

}  // namespace uavkf::sim
