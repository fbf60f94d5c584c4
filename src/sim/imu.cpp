#include "uavkf/sim/imu.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace uavkf::sim {

ImuParams mems_imu() {
  constexpr double kDeg = std::numbers::pi / 180.0;
  constexpr double kG = 9.80665;
  ImuParams p;
  p.rate_hz = 250.0;
  // Gyro: 0.005 °/s/√Hz white noise, 5 °/h/√h-class bias instability modelled as a random
  // walk of 3e-5 rad/s²/√Hz, ±0.5 °/s turn-on bias, 0.3% scale, 0.1° misalignment,
  // ±2000 °/s range, 16-bit quantisation.
  p.gyro.noise_density = 0.005 * kDeg;
  p.gyro.bias_random_walk = 3e-5;
  p.gyro.turn_on_bias_sigma = 0.5 * kDeg;
  p.gyro.scale_factor = Vec<3>::Constant(0.003);
  p.gyro.misalignment_rad = Vec<3>::Constant(0.1 * kDeg);
  p.gyro.range = 2000.0 * kDeg;
  p.gyro.resolution = 2.0 * p.gyro.range / 65536.0;
  // Accelerometer: 120 µg/√Hz, 4e-4 m/s³/√Hz bias walk, 40 mg turn-on bias, 0.5% scale,
  // 0.1° misalignment, ±16 g range, 16-bit quantisation.
  p.accel.noise_density = 120e-6 * kG;
  p.accel.bias_random_walk = 4e-4;
  p.accel.turn_on_bias_sigma = 0.04 * kG;
  p.accel.scale_factor = Vec<3>::Constant(0.005);
  p.accel.misalignment_rad = Vec<3>::Constant(0.1 * kDeg);
  p.accel.range = 16.0 * kG;
  p.accel.resolution = 2.0 * p.accel.range / 65536.0;
  return p;
}

Imu::Imu(ImuParams params, std::uint64_t seed) : params_(std::move(params)), rng_(seed) {
  if (!(params_.rate_hz > 0.0)) throw std::invalid_argument("IMU: rate_hz must be > 0");
  for (const InertialSensorParams* s : {&params_.gyro, &params_.accel})
    if (s->noise_density < 0.0 || s->bias_random_walk < 0.0 || s->turn_on_bias_sigma < 0.0 ||
        !(s->range > 0.0) || s->resolution < 0.0)
      throw std::invalid_argument("IMU: noise, bias and resolution must be >= 0, range > 0");
  for (int i = 0; i < 3; ++i) gyro_bias_(i) = params_.gyro.turn_on_bias_sigma * normal_(rng_);
  for (int i = 0; i < 3; ++i) accel_bias_(i) = params_.accel.turn_on_bias_sigma * normal_(rng_);
}

Vec<3> Imu::apply(const InertialSensorParams& p, const Vec<3>& truth, Vec<3>& bias) {
  const double dt = 1.0 / params_.rate_hz;
  Eigen::Matrix3d misalign = Eigen::Matrix3d::Identity();  // small-angle, symmetric coupling
  const Vec<3>& m = p.misalignment_rad;
  misalign(0, 1) = m.z(), misalign(1, 0) = m.z();
  misalign(0, 2) = m.y(), misalign(2, 0) = m.y();
  misalign(1, 2) = m.x(), misalign(2, 1) = m.x();
  const Eigen::Matrix3d M = (Vec<3>::Ones() + p.scale_factor).asDiagonal() * misalign;
  Vec<3> y = M * truth + bias;
  const double white = p.noise_density * std::sqrt(params_.rate_hz);  // σ of one sample
  for (int i = 0; i < 3; ++i) y(i) += white * normal_(rng_);
  for (int i = 0; i < 3; ++i) bias(i) += p.bias_random_walk * std::sqrt(dt) * normal_(rng_);
  y = y.cwiseMax(-p.range).cwiseMin(p.range);
  if (p.resolution > 0.0) y = (y / p.resolution).array().round().matrix() * p.resolution;
  return y;
}

ImuSample Imu::measure(double t_s, const Vec<3>& omega_b, const Vec<3>& specific_force_b) {
  const double dt = 1.0 / params_.rate_hz;
  ImuSample s{t_s,
              dt,
              apply(params_.gyro, omega_b, gyro_bias_),
              apply(params_.accel, specific_force_b, accel_bias_),
              Vec<3>::Zero(),
              Vec<3>::Zero()};
  s.delta_angle_rad = s.gyro_radps * dt;
  s.delta_velocity_mps = s.accel_mps2 * dt;
  return s;
}

}  // namespace uavkf::sim
