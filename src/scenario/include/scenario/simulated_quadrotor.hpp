#pragma once
// What the quadrotor identification (sysid/quadrotor_identification.hpp) and the rotor
// effectiveness estimation (fdi/rotor_effectiveness.hpp) are told of a simulated flight, and
// the truth the identification is scored against: shared by the tool and the tests. Here,
// beside the scenarios, because it needs the simulator and the estimators, which know nothing
// of each other.
#include <array>

#include "uavkf/control/fault_tolerant.hpp"
#include "uavkf/fdi/rotor_effectiveness.hpp"

#include "uavkf/sim/simulator.hpp"
#include "uavkf/sysid/quadrotor_identification.hpp"

namespace uavkf::scenario {

/// The airframe's geometry and limits, the drive's efficiency and the avionics' load (bench
/// figures), and how the simulator stamps its log (a command at the end of the physics step it
/// drove, an IMU sample at the end of the steps it averages, the power at a step's start).
inline sysid::QuadrotorKnowns quadrotor_knowns(const sim::SimulationConfig& f) {
  sysid::QuadrotorKnowns k;
  k.arm_m = f.vehicle.arm_m;
  k.gravity_mps2 = f.vehicle.gravity_mps2;
  k.rotor_speed_min_radps = f.vehicle.rotor_speed_min_radps;
  k.rotor_speed_max_radps = f.vehicle.rotor_speed_max_radps;
  k.propulsion_efficiency = f.battery.propulsion_efficiency;
  k.avionics_current_a = f.battery.avionics_current_a;
  k.command_hold = sysid::QuadrotorKnowns::CommandHold::UntilStamp;
  k.imu_time_offset_s = -0.5 * (1.0 / f.imu.rate_hz - 1.0 / f.physics_rate_hz);
  k.power_time_offset_s = -1.0 / f.physics_rate_hz;
  return k;
}

/// The vehicle's parameters in identify_quadrotor's order.
inline std::array<double, 10> quadrotor_truth(const sim::QuadrotorParams& v) {
  return {v.mass_kg,
          v.thrust_coefficient,
          v.torque_coefficient,
          v.linear_drag_nspm.x(),
          v.linear_drag_nspm.z(),
          v.rotor_drag_nspmrad,
          v.inertia_kgm2.x(),
          v.inertia_kgm2.y(),
          v.inertia_kgm2.z(),
          v.motor_time_constant_s};
}

using control::rotor_craft;  ///< the rotor-effectiveness model's parameters of a simulated vehicle
using control::rotor_effectiveness_noise;  ///< the IMU's per-sample noise, the rest the defaults

}  // namespace uavkf::scenario
