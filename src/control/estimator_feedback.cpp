#include "uavkf/control/estimator_feedback.hpp"

#include <utility>

namespace uavkf::control {

template <class Ins>
InsFeedback<Ins>::InsFeedback(const sim::QuadrotorState& preflight, InsFeedbackParams p)
    : p_(std::move(p)), fed_(preflight) {}

template <class Ins>
InsFeedback<Ins>::~InsFeedback() = default;

template <class Ins>
sim::QuadrotorState InsFeedback<Ins>::state(double t_s, const sim::QuadrotorState& /*truth*/,
                                            const FlightLog& log) {
  if (!horizon_) {
    if (log.imu.empty() || log.mag.empty() || log.mag.front().t_received_s > t_s) return fed_;
    Ins ins(p_.ins, p_.aids);
    if (ins.initialise(log.imu.front(), &log.mag.front().field_b_gauss, fed_.p_n,
                       p_.initial_position_sigma_m) != Status::Accepted)
      return fed_;
    horizon_ = std::make_unique<Horizon>(std::move(ins), p_.horizon);
    imu_ = 1;  // the first IMU sample levelled it and the first magnetometer reading headed it:
    mag_ = 1;  // neither is fused again
  }
  // Every sample that has reached the estimator by t_s, aiding samples before the IMU sample
  // that follows them (the horizon sorts by validity time).
  const auto deliver = [&](const auto& stream, std::size_t& next) {
    for (; next < stream.size() && stream[next].t_received_s <= t_s; ++next) horizon_->push(stream[next]);
  };
  deliver(log.gnss, gnss_);
  deliver(log.baro, baro_);
  deliver(log.mag, mag_);
  for (; imu_ < log.imu.size() && log.imu[imu_].t_s <= t_s; ++imu_) horizon_->push_imu(log.imu[imu_]);

  const nav::NavOutput& out = horizon_->output();
  fed_.p_n = out.p_n;
  fed_.v_n = out.v_n;
  fed_.q_nb = out.q_nb;
  fed_.omega_b =
      log.imu[imu_ - 1].gyro_radps - horizon_->estimator().belief().mean.template get<nav::kGyroBias>();
  return fed_;
}

AhrsFeedback::AhrsFeedback(const sim::QuadrotorState& preflight, nav::KalmanAhrsParams p)
    : ahrs_(p), fed_(preflight) {}

sim::QuadrotorState AhrsFeedback::state(double t_s, const sim::QuadrotorState& truth, const FlightLog& log) {
  fed_.p_n = truth.p_n;  // the position's estimator is not the one measured here
  fed_.v_n = truth.v_n;
  for (; imu_ < log.imu.size() && log.imu[imu_].t_s <= t_s; ++imu_) {
    const ImuSample& s = log.imu[imu_];
    // The newest magnetometer reading that has arrived, each used once.
    const Vec<3>* mag = nullptr;
    for (; mag_ < log.mag.size() && log.mag[mag_].t_received_s <= s.t_s; ++mag_)
      mag = &log.mag[mag_].field_b_gauss;
    // Started on the first sample with a magnetometer reading (levelled and headed at once).
    if (!ahrs_.initialised() && !mag) continue;
    ahrs_.update(s.gyro_radps, s.accel_mps2, mag, ahrs_.initialised() ? s.dt_s : 0.0);
    if (ahrs_.initialised()) {
      fed_.q_nb = ahrs_.attitude();
      fed_.omega_b = s.gyro_radps - ahrs_.gyro_bias();
    }
  }
  return fed_;
}

template class InsFeedback<nav::InsEkf>;
template class InsFeedback<nav::InsUkf>;

}  // namespace uavkf::control
