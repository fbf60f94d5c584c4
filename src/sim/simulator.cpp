#include "uavkf/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>

namespace uavkf::sim {
namespace {

// A stream sampled every `every` physics steps: each rate divides the physics rate, so
// sample intervals are exact (an IMU's dt is its period, not a jittered one).
class Schedule {
 public:
  Schedule(const char* stream, double rate_hz, double physics_rate_hz, bool enabled = true) {
    if (!enabled) {
      every_ = -1;
      return;
    }
    const double ratio = physics_rate_hz / rate_hz;
    every_ = std::lround(ratio);
    if (!(rate_hz > 0.0) || every_ < 1 || std::abs(ratio - static_cast<double>(every_)) > 1e-9)
      throw std::invalid_argument(std::string("simulation: the ") + stream + " rate (" +
                                  std::to_string(rate_hz) + " Hz) must divide the physics rate (" +
                                  std::to_string(physics_rate_hz) + " Hz)");
  }
  bool due(long step) const { return every_ > 0 && step % every_ == 0; }
  long every() const { return every_; }

 private:
  long every_ = 1;
};

// One inertial unit: its IMU, its magnetometer and the faults that hit it.
struct InertialUnit {
  Imu imu;
  Magnetometer mag;
  SensorFaults faults;
};

}  // namespace

FlightLog simulate(const SimulationConfig& config, const std::function<void(double)>& progress) {
  return simulate(config, ClosedLoop{}, progress);
}

double flight_log_bytes(const SimulationConfig& c) {
  const auto stream = [&](double rate_hz, std::size_t bytes, bool on = true) {
    return on && rate_hz > 0.0 ? c.duration_s * rate_hz * static_cast<double>(bytes) : 0.0;
  };
  const double units = c.imu_units;
  return stream(c.truth_rate_hz, sizeof(TruthSample) + sizeof(MotorSample)) +
         units * (stream(c.imu.rate_hz, sizeof(ImuSample)) + stream(c.mag.rate_hz, sizeof(MagSample))) +
         stream(c.gnss.rate_hz, sizeof(GnssSample)) + stream(c.baro.rate_hz, sizeof(BaroSample)) +
         stream(c.range.rate_hz, sizeof(RangeSample), c.range.enabled) +
         stream(c.flow.rate_hz, sizeof(FlowSample), c.flow.enabled) +
         stream(c.uwb.rate_hz, sizeof(UwbSample), c.uwb.enabled) +
         stream(c.battery.monitor.rate_hz, sizeof(BatterySample));
}

void check_flyable(const SimulationConfig& c) {
  if (!(c.physics_rate_hz > 0.0) || !(c.duration_s > 0.0) || !std::isfinite(c.physics_rate_hz) ||
      !std::isfinite(c.duration_s))
    throw std::invalid_argument("simulation: physics_rate_hz and duration_s must be finite and > 0");
  // Checked before anything is allocated: at least one physics step, at most kMaxPhysicsSteps
  // (27.8 h at 1 kHz), and a log that fits in kMaxFlightLogBytes.
  const double steps = std::round(c.duration_s * c.physics_rate_hz);
  if (!(steps >= 1.0) || steps > static_cast<double>(kMaxPhysicsSteps))
    throw std::invalid_argument((std::ostringstream{} << "simulation: duration_s x physics_rate_hz = "
                                                      << c.duration_s * c.physics_rate_hz
                                                      << " steps, must be between 1 and " << kMaxPhysicsSteps)
                                    .str());
  if (const double bytes = flight_log_bytes(c); !(bytes <= kMaxFlightLogBytes))
    throw std::invalid_argument((std::ostringstream{} << "simulation: the flight's log would take "
                                                      << bytes / 1e9 << " GB (more than "
                                                      << kMaxFlightLogBytes / 1e9
                                                      << " GB): shorten duration_s or lower the rates")
                                    .str());
}

FlightLog simulate(const SimulationConfig& c, const ClosedLoop& loop,
                   const std::function<void(double)>& progress) {
  check_flyable(c);
  const double steps_d = std::round(c.duration_s * c.physics_rate_hz);
  const Schedule truth_due("truth", c.truth_rate_hz, c.physics_rate_hz),
      imu_due("IMU", c.imu.rate_hz, c.physics_rate_hz), gnss_due("GNSS", c.gnss.rate_hz, c.physics_rate_hz),
      baro_due("barometer", c.baro.rate_hz, c.physics_rate_hz),
      mag_due("magnetometer", c.mag.rate_hz, c.physics_rate_hz),
      range_due("range finder", c.range.rate_hz, c.physics_rate_hz, c.range.enabled),
      flow_due("optical flow", c.flow.rate_hz, c.physics_rate_hz, c.flow.enabled),
      uwb_due("UWB", c.uwb.rate_hz, c.physics_rate_hz, c.uwb.enabled),
      battery_due("battery monitor", c.battery.monitor.rate_hz, c.physics_rate_hz);
  if (static_cast<double>(truth_due.every()) > steps_d)
    throw std::invalid_argument(
        "simulation: duration_s is shorter than one truth sample (1 / truth_rate_hz)");
  const QuadrotorDynamics quad(c.vehicle);
  FlightController cascaded_pid(quad, c.gains);
  Controller& controller = loop.controller ? *loop.controller : cascaded_pid;
  // One seed per stream, derived from the run's seed (splitmix-style constants); inertial unit
  // u's IMU, magnetometer and faults at 16 u + 1, 4, 5 (unit 0's are those of one unit).
  if (c.imu_units < 1 || c.imu_units > kMaxImuUnits)
    throw std::invalid_argument("simulation: imu_units must be 1.." + std::to_string(kMaxImuUnits));
  for (const SensorFault& f : c.sensor_faults) {
    if (f.unit < 0 || f.unit >= c.imu_units || (f.unit > 0 && !is_inertial(f.channel)))
      throw std::invalid_argument(
          "sensor fault: unit must be 0..imu_units - 1 (above 0 only for gyro, accel, mag)");
  }
  const auto stream_seed = [&](std::uint64_t stream) { return c.seed * 0x9e3779b97f4a7c15ULL + stream; };
  std::vector<InertialUnit> units;
  for (int u = 0; u < c.imu_units; ++u) {
    std::vector<SensorFault> of_unit;
    std::copy_if(c.sensor_faults.begin(), c.sensor_faults.end(), std::back_inserter(of_unit),
                 [&](const SensorFault& f) { return f.unit == u; });
    const std::uint64_t base = 16 * static_cast<std::uint64_t>(u);
    units.push_back({Imu(c.imu, stream_seed(base + 1)), Magnetometer(c.mag, stream_seed(base + 4)),
                     SensorFaults(std::move(of_unit), stream_seed(base + 5))});
  }
  SensorFaults& faults = units.front().faults;  // every other sensor's faults are unit 0's
  GnssReceiver gnss(c.gnss, stream_seed(2));
  Barometer baro(c.baro, stream_seed(3));
  RangeFinder range(c.range, c.seed * 0x9e3779b97f4a7c15ULL + 6);
  OpticalFlowSensor flow(c.flow, c.seed * 0x9e3779b97f4a7c15ULL + 7);
  UwbRadio uwb(c.uwb, c.seed * 0x9e3779b97f4a7c15ULL + 8);
  Battery battery(c.battery);
  WindField wind(c.wind, c.seed * 0x9e3779b97f4a7c15ULL + 10);
  Vec3 wind_n;
  BatteryMonitor battery_monitor(c.battery.monitor, c.seed * 0x9e3779b97f4a7c15ULL + 9);
  for (const ActuatorFault& f : c.actuator_faults)
    if (f.rotor < 0 || f.rotor > 3 || !(f.end_s > f.start_s) || f.effectiveness < 0.0)
      throw std::invalid_argument("actuator fault: rotor 0..3, end_s > start_s, effectiveness >= 0");
  Vec4 stuck_speed = Vec4::Constant(-1.0);  // < 0: not (yet) stuck

  QuadrotorState x = c.initial;
  if (x.rotor_speed_radps.isZero()) x.rotor_speed_radps = Vec4::Constant(quad.hover_rotor_speed());
  FlightLog log;
  log.source = "simulation";
  if (c.uwb.enabled) log.uwb_anchors = c.uwb.anchors;
  log.redundant_imu.resize(units.size() - 1);
  log.redundant_mag.resize(units.size() - 1);
  const double dt = 1.0 / c.physics_rate_hz;
  const long steps = static_cast<long>(steps_d);
  Vec3 omega_sum = Vec3::Zero(), force_sum = Vec3::Zero();
  int imu_steps = 0;
  long reported = -1;
  for (long k = 1; k <= steps; ++k) {
    const double t0 = static_cast<double>(k - 1) * dt, t = static_cast<double>(k) * dt;
    const Reference reference = reference_at(c.trajectory, t0);
    const QuadrotorState fed = loop.feedback ? loop.feedback->state(t0, x, log) : x;
    Vec4 command = controller.command({t0, dt, fed, reference, log});
    if (!command.allFinite())
      throw FlightDiverged((std::ostringstream{}
                            << "simulation: the controller commanded a non-finite rotor speed at t = " << t0
                            << " s")
                               .str());
    // Recorded at the truth samples' times: the step that starts at the sample's time.
    if (loop.record && k > 1 && truth_due.due(k - 1))
      loop.record->push_back({t0, reference, fed.p_n, fed.v_n, fed.q_nb, command});
    x.rotor_effectiveness.setOnes();
    for (const ActuatorFault& f : c.actuator_faults) {
      if (t0 < f.start_s || t0 >= f.end_s) {
        if (f.stuck) stuck_speed(f.rotor) = -1.0;
        continue;
      }
      x.rotor_effectiveness(f.rotor) *= f.effectiveness;
      if (f.stuck) {
        if (stuck_speed(f.rotor) < 0.0) stuck_speed(f.rotor) = x.rotor_speed_radps(f.rotor);
        command(f.rotor) = stuck_speed(f.rotor);
      }
    }
    // The pack supplies the motors' power at the start of the step (current held over it).
    // The vehicle is not limited by the pack: thrust stays as commanded when the pack is
    // saturated or empty (no brown-out model); the SOC and voltage in the log show it.
    battery.step(battery.load_for_shaft_power(shaft_power_w(c.vehicle, x)).current_a, dt);
    // Wind evaluated at the step's start and held over it (like the rotor commands); the
    // turbulence's scales use the height above the ground and the airspeed (frozen field).
    wind_n = wind.step(t0, dt, c.range.ground_z_n_m - x.p_n.z(), (x.v_n - c.wind.mean_n_mps).norm());
    x = quad.step(x, command, wind_n, dt);
    if (!x.p_n.allFinite() || !x.v_n.allFinite() || !x.q_nb.coeffs().allFinite() || !x.omega_b.allFinite() ||
        !x.rotor_speed_radps.allFinite())
      throw FlightDiverged((std::ostringstream{}
                            << "simulation: the vehicle's state is no longer finite at t = " << t
                            << " s (check the vehicle's mass and inertia, the wind "
                               "and the trajectory)")
                               .str());
    const Vec3 specific_force = quad.wrench(x, wind_n).force_b / c.vehicle.mass_kg;
    omega_sum += x.omega_b;
    force_sum += specific_force;
    ++imu_steps;
    if (truth_due.due(k)) {  // truth and the motors at the truth rate
      log.truth.push_back({t, x.p_n, x.v_n, x.q_nb, x.omega_b, specific_force, wind_n, battery.state().soc});
      log.motors.push_back({t, command, x.rotor_speed_radps});
    }
    if (imu_due.due(k)) {  // the mean true rate and specific force over the interval
      for (std::size_t u = 0; u < units.size(); ++u) {
        ImuSample s = units[u].imu.measure(t, omega_sum / imu_steps, force_sum / imu_steps);
        const bool gyro_kept = units[u].faults.apply(t, SensorChannel::Gyro, s.gyro_radps);
        const bool accel_kept = units[u].faults.apply(t, SensorChannel::Accel, s.accel_mps2);
        s.delta_angle_rad = s.gyro_radps * s.dt_s;
        s.delta_velocity_mps = s.accel_mps2 * s.dt_s;
        if (gyro_kept && accel_kept) (u == 0 ? log.imu : log.redundant_imu[u - 1]).push_back(s);
      }
      omega_sum.setZero();
      force_sum.setZero();
      imu_steps = 0;
    }
    if (gnss_due.due(k)) {  // a GNSS fault acts on the position fix
      GnssSample s = gnss.measure(t, x.p_n, x.v_n);
      if (faults.apply(t, SensorChannel::Gnss, s.p_n)) log.gnss.push_back(s);
    }
    if (baro_due.due(k)) {
      BaroSample s = baro.measure(t, x.p_n);
      Vec3 v{s.altitude_m, 0.0, 0.0};
      if (faults.apply(t, SensorChannel::Baro, v)) log.baro.push_back({s.t_s, s.t_received_s, v.x()});
    }
    if (mag_due.due(k))
      for (std::size_t u = 0; u < units.size(); ++u) {
        MagSample s = units[u].mag.measure(t, x.p_n, x.q_nb);
        if (units[u].faults.apply(t, SensorChannel::Mag, s.field_b_gauss))
          (u == 0 ? log.mag : log.redundant_mag[u - 1]).push_back(s);
      }
    if (range_due.due(k)) {
      if (std::optional<RangeSample> s = range.measure(t, x.p_n, x.q_nb)) {
        Vec3 v{s->range_m, 0.0, 0.0};
        if (faults.apply(t, SensorChannel::Range, v)) log.range.push_back({s->t_s, s->t_received_s, v.x()});
      }
    }
    if (c.flow.enabled) {
      flow.integrate(dt, x.p_n, x.v_n, x.q_nb, x.omega_b);
      if (flow_due.due(k)) {
        FlowSample s = flow.measure(t);
        Vec3 v{s.flow_rad.x(), s.flow_rad.y(), 0.0};
        if (faults.apply(t, SensorChannel::Flow, v)) {
          s.flow_rad = v.head<2>();
          log.flow.push_back(s);
        }
      }
    }
    if (uwb_due.due(k)) {
      UwbSample s = uwb.measure(t, x.p_n);
      Vec3 v{s.range_m, 0.0, 0.0};
      if (faults.apply(t, SensorChannel::Uwb, v)) {
        s.range_m = v.x();
        log.uwb.push_back(s);
      }
    }
    if (battery_due.due(k)) log.battery.push_back(battery_monitor.measure(t, battery));
    if (progress && k * 100 / steps != reported) {
      reported = k * 100 / steps;
      progress(static_cast<double>(k) / static_cast<double>(steps));
    }
  }
  return log;
}

}  // namespace uavkf::sim
