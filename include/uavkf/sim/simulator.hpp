#pragma once
// A simulated flight: the quadrotor at the physics rate (RK4), the flight controller closing
// the loop on the true state (or another controller on an estimate: closed_loop.hpp), and
// every sensor at its own rate, written into a FlightLog.
// Same configuration and seed, bit-identical log: every random stream is seeded from `seed`.
// Every stream's rate must divide the physics rate (exact sample intervals). Range finder,
// optical flow and UWB can be switched off (`enabled`).
#include <cstdint>
#include <functional>
#include <stdexcept>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/sim/battery.hpp"
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/faults.hpp"
#include "uavkf/sim/flight_controller.hpp"
#include "uavkf/sim/imu.hpp"
#include "uavkf/sim/optical_flow.hpp"
#include "uavkf/sim/quadrotor.hpp"
#include "uavkf/sim/range_finder.hpp"
#include "uavkf/sim/sensors.hpp"
#include "uavkf/sim/trajectory.hpp"
#include "uavkf/sim/uwb.hpp"
#include "uavkf/sim/wind.hpp"

namespace uavkf::sim {

struct SimulationConfig {
  QuadrotorParams vehicle = quadrotor_450mm();
  ControllerGains gains;
  Trajectory trajectory = Hover{Vec3{0.0, 0.0, -2.0}};
  QuadrotorState initial;  ///< rotor speeds default to hover when left at zero
  WindParams wind;         ///< mean + Dryden turbulence + gusts
  ImuParams imu = mems_imu();
  GnssParams gnss;
  BaroParams baro;
  MagParams mag;
  /// Inertial units (an IMU and a magnetometer each, all of `imu` and `mag`'s model, each with
  /// its own turn-on biases and noise from its own seeded streams; unit 0's draws are those of
  /// a vehicle with one unit): FlightLog::imu/mag and FlightLog::redundant_imu/redundant_mag.
  int imu_units = 1;
  RangeFinderParams range;
  OpticalFlowParams flow;
  UwbParams uwb;
  BatteryParams battery = battery_450mm();  ///< its monitor: battery.monitor
  std::vector<SensorFault> sensor_faults;
  std::vector<ActuatorFault> actuator_faults;
  double duration_s = 10.0;
  double physics_rate_hz = 1000.0;
  double truth_rate_hz = 100.0;
  std::uint64_t seed = 1;
};

/// A flight that stopped being flyable: the vehicle's state or a rotor command went non-finite
/// (a diverging controller or estimator, an impossible vehicle); what a campaign records as
/// "diverged" rather than as a failure of the campaign.
struct FlightDiverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The most inertial units one vehicle may carry (SimulationConfig::imu_units).
inline constexpr int kMaxImuUnits = 16;

/// The most physics steps one flight may take (duration_s × physics_rate_hz): 27.8 h at 1 kHz.
inline constexpr long kMaxPhysicsSteps = 100'000'000;

/// The most memory one flight's log may take (flight_log_bytes): 2 GB, half of a 4 GB machine.
inline constexpr double kMaxFlightLogBytes = 2e9;

/// The bytes the flight's log will hold: every stream's samples at its rate over duration_s.
double flight_log_bytes(const SimulationConfig& config);

/// Throws std::invalid_argument when simulate() would refuse the flight before its first step
/// (non-finite or non-positive duration or rate, no step, more than kMaxPhysicsSteps, a log
/// beyond kMaxFlightLogBytes): a campaign checks its flights with it before it starts.
void check_flyable(const SimulationConfig& config);

/// Runs the flight; `progress(fraction)` is called about every 1% when given. Throws
/// std::invalid_argument for a configuration it cannot fly (check_flyable, and a rate that
/// does not divide the physics rate) and FlightDiverged when the vehicle's state stops being
/// finite.
FlightLog simulate(const SimulationConfig& config, const std::function<void(double)>& progress = {});

/// The same flight with the loop closed by `loop` (closed_loop.hpp): another controller,
/// an estimate fed back instead of the truth, the loop recorded. Deterministic for a seed
/// when the controller and the feedback are. Throws FlightDiverged also when the
/// controller commands a non-finite rotor speed.
FlightLog simulate(const SimulationConfig& config, const ClosedLoop& loop,
                   const std::function<void(double)>& progress = {});

}  // namespace uavkf::sim
