#pragma once
// Reference trajectories for the flight controller: position, velocity, acceleration and yaw
// as closed-form functions of time, so a test knows the exact reference at every instant.
// NED, metres, seconds; yaw in rad about z_n (down), 0 = north.
#include <variant>
#include <vector>

#include "uavkf/core/types.hpp"

namespace uavkf::sim {

struct Reference {
  Vec<3> p_n = Vec<3>::Zero();
  Vec<3> v_n = Vec<3>::Zero();
  Vec<3> a_n = Vec<3>::Zero();
  double yaw_rad = 0.0;
};

/// Hold a point.
struct Hover {
  Vec<3> p_n = Vec<3>::Zero();
  double yaw_rad = 0.0;
};

/// Hold `from`, then at `t_step` jump the setpoint to `to` (a step input for the controller).
struct Step {
  Vec<3> from_n = Vec<3>::Zero();
  Vec<3> to_n = Vec<3>::Zero();
  double t_step_s = 1.0;
};

/// Horizontal circle at constant speed around `center_n`, counter-clockwise seen from above;
/// yaw north, or along the direction of travel (PX4's MPC_YAW_MODE "towards waypoint": the
/// body axes then turn once per lap, which makes body-fixed sensor biases observable).
struct Circle {
  Vec<3> center_n = Vec<3>::Zero();
  double radius_m = 2.0;
  double period_s = 10.0;
  bool face_forward = false;
};

/// Lemniscate of Gerono in the horizontal plane: x = a sin(ωt), y = (a/2) sin(2ωt); optionally
/// with a vertical oscillation z = h sin(2πt/T_z) and a yaw oscillation ψ = ψ₀ sin(2πt/T_ψ), so
/// that one flight moves along and about every axis (an identification manoeuvre: the
/// vertical drag and the yaw inertia need vertical speed and yaw acceleration).
struct FigureEight {
  Vec<3> center_n = Vec<3>::Zero();
  double size_m = 3.0;  ///< a: half the length of the figure
  double period_s = 12.0;
  double vertical_amplitude_m = 0.0;  ///< h
  double vertical_period_s = 7.0;     ///< T_z
  double yaw_amplitude_rad = 0.0;     ///< ψ₀
  double yaw_period_s = 5.0;          ///< T_ψ
};

/// Straight segments between waypoints at a cruise speed, with a smooth (cosine) speed
/// profile on each segment so velocity is continuous and zero at every waypoint.
struct Waypoints {
  std::vector<Vec<3>> points_n;
  double speed_mps = 2.0;  ///< mean speed along a segment
};

using Trajectory = std::variant<Hover, Step, Circle, FigureEight, Waypoints>;

Reference reference_at(const Trajectory& trajectory, double t);

}  // namespace uavkf::sim
