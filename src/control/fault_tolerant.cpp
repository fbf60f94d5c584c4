#include "uavkf/control/fault_tolerant.hpp"

#include <limits>

namespace uavkf::control {

fdi::RotorCraft rotor_craft(const sim::QuadrotorParams& v) {
  const sim::QuadrotorDynamics dynamics(v);
  fdi::RotorCraft craft;
  craft.mass_kg = v.mass_kg;
  craft.thrust_coefficient = v.thrust_coefficient;
  craft.torque_coefficient = v.torque_coefficient;
  craft.inertia_kgm2 = v.inertia_kgm2;
  for (int i = 0; i < 4; ++i) {
    craft.rotor_b[i] = dynamics.rotor_position_b(i);
    craft.spin[i] = dynamics.spin_sign(i);
  }
  return craft;
}

fdi::RotorEffectivenessNoise rotor_effectiveness_noise(const sim::ImuParams& imu,
                                                       fdi::RotorEffectivenessNoise n) {
  n.gyro_sigma_radps = sim::per_sample_sigma(imu.gyro, imu.rate_hz);
  n.accel_sigma_mps2 = sim::per_sample_sigma(imu.accel, imu.rate_hz);
  return n;
}

FaultTolerantController::FaultTolerantController(sim::Controller& inner, const FaultTolerantParams& p)
    : inner_(inner), estimator_(p.craft, p.noise, p.method), isolator_(p.isolation) {}

Vec4 FaultTolerantController::command(const sim::ControlInput& in) {
  const FlightLog& log = in.log;
  if (log.motors.empty()) return inner_.command(in);
  fdi::RotorSpeedTrack speeds(log.motors, speed_index_);
  // Each IMU sample once the ESC speeds cover its interval (as the offline estimate takes them).
  for (; imu_ < log.imu.size() && log.motors.back().t_s >= log.imu[imu_].t_s; ++imu_) {
    const ImuSample& s = log.imu[imu_];
    const Vec4 start = speeds.at(s.t_s - s.dt_s), middle = speeds.at(s.t_s - 0.5 * s.dt_s);
    if (estimator_.step(s, start, middle) != Status::Accepted) continue;
    isolator_.step({s.t_s, estimator_.effectiveness(), estimator_.covariance(), estimator_.nis()});
    Vec4 allocation = Vec4::Ones();
    bool faulty = false;
    for (const fdi::RotorFaultAlarm& a : isolator_.alarms())
      if (a.end_s == std::numeric_limits<double>::infinity()) {
        allocation(a.rotor) = estimator_.effectiveness()(a.rotor);
        faulty = true;
      }
    if (faulty || reallocated_) {
      if (inner_.set_rotor_effectiveness(allocation) && faulty && std::isnan(reallocated_s_))
        reallocated_s_ = s.t_s;
      reallocated_ = faulty;
    }
  }
  speed_index_ = speeds.index();
  return inner_.command(in);
}

}  // namespace uavkf::control
