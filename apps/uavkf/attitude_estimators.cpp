#include "attitude_estimators.hpp"

#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/nav/mahony.hpp"

namespace uavkf::app {
namespace {

// The latest magnetometer reading at each IMU sample (nullptr before the first) and whether
// it arrived since the previous IMU sample.
class MagCursor {
 public:
  explicit MagCursor(const std::vector<MagSample>& mag) : mag_(mag) {}
  const Vec<3>* at(double t_s, bool& fresh) {
    fresh = false;
    while (next_ < mag_.size() && mag_[next_].t_s <= t_s) {
      ++next_;
      fresh = true;
    }
    return next_ == 0 ? nullptr : &mag_[next_ - 1].field_b_gauss;
  }

 private:
  const std::vector<MagSample>& mag_;
  std::size_t next_ = 0;
};

// The complementary filters start from the TRIAD attitude of the first sample (with the first
// magnetometer reading in 9D; the Kalman AHRS initialises itself the same way).
template <class Filter>
AttitudeTrack run_complementary(Filter filter, const FlightLog& log, bool nine_d) {
  MagCursor mag(log.mag);
  bool fresh = false;
  const Vec<3>* mag0 = nine_d ? MagCursor(log.mag).at(log.imu.front().t_s, fresh) : nullptr;
  if (const auto q0 = nav::attitude_from_accel_mag(log.imu.front().accel_mps2, mag0)) {
    auto s = filter.state();
    s.q_nb = *q0;
    filter.set_state(s);
  }
  AttitudeTrack out;
  out.q_nb.reserve(log.imu.size());
  for (std::size_t k = 0; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    const double dt = k == 0 ? 0.0 : s.dt_s;
    const Vec<3>* m = nine_d ? mag.at(s.t_s, fresh) : nullptr;
    if (m) {
      filter.update(s.gyro_radps, s.accel_mps2, *m, dt);
    } else {
      filter.update(s.gyro_radps, s.accel_mps2, dt);
    }
    out.q_nb.push_back(filter.q_nb());
  }
  return out;
}

template <class Ahrs>
AttitudeTrack run_kalman(const FlightLog& log, bool nine_d) {
  Ahrs ahrs;  // the one common parameter set
  MagCursor mag(log.mag);
  AttitudeTrack out;
  out.q_nb.reserve(log.imu.size());
  out.cov.reserve(log.imu.size());
  for (const ImuSample& s : log.imu) {
    bool fresh = false;
    const Vec<3>* m = nine_d ? mag.at(s.t_s, fresh) : nullptr;
    ahrs.update(s.gyro_radps, s.accel_mps2, fresh ? m : nullptr, s.dt_s);
    out.q_nb.push_back(ahrs.attitude());
    out.cov.push_back(ahrs.belief().cov.template topLeftCorner<3, 3>());
  }
  return out;
}

}  // namespace

const std::vector<AttitudeEstimator>& attitude_estimators() {
  static const std::vector<AttitudeEstimator> all = {
      {"mekf", eval::EstimatorFamily::Ekf, "multiplicative EKF (nav/kalman_ahrs.hpp)",
       run_kalman<nav::AttitudeMekf>},
      {"ukf", eval::EstimatorFamily::Ukf, "quaternion UKF, same models (nav/kalman_ahrs.hpp)",
       run_kalman<nav::AttitudeUkf>},
      {"madgwick", eval::EstimatorFamily::Complementary,
       "Madgwick, beta 0.12, the paper's magnetic reference",
       [](const FlightLog& log, bool nine_d) {
         return run_complementary(
             nav::Madgwick({.beta = 0.12, .mag_reference = nav::MadgwickMagReference::Paper}), log, nine_d);
       }},
      {"madgwick-c", eval::EstimatorFamily::Complementary,
       "Madgwick, beta 0.12, the original C code's halved reference (the published one)",
       [](const FlightLog& log, bool nine_d) {
         return run_complementary(
             nav::Madgwick({.beta = 0.12, .mag_reference = nav::MadgwickMagReference::HalvedAsOriginalC}),
             log, nine_d);
       }},
      {"mahony", eval::EstimatorFamily::Complementary,
       "Mahony, Kp 0.74, Ki 0.0012 (the published common parameters)",
       [](const FlightLog& log, bool nine_d) {
         return run_complementary(nav::Mahony({.kp = 0.74, .ki = 0.0012}), log, nine_d);
       }},
  };
  return all;
}

}  // namespace uavkf::app
