// The IMU model's noise against its configured densities, by the Allan deviation, and its
// deterministic error terms against closed forms.
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/eval/allan_deviation.hpp"
#include "uavkf/sim/imu.hpp"

namespace uavkf::sim {
namespace test_imu {

// A still IMU for `seconds`: the gyro x and accel z channel series (truth zero / −g).
struct Series {
  std::vector<double> gyro, accel;
};
Series record(const ImuParams& p, double seconds, std::uint64_t seed) {
  Imu imu(p, seed);
  Series s;
  const int n = static_cast<int>(seconds * p.rate_hz);
  for (int k = 0; k < n; ++k) {
    const ImuSample y = imu.measure(k / p.rate_hz, Vec<3>::Zero(), Vec<3>{0.0, 0.0, -9.80665});
    s.gyro.push_back(y.gyro_radps.x());
    s.accel.push_back(y.accel_mps2.z());
  }
  return s;
}

// White noise only, 1000 s at 250 Hz: at τ = 1 s the overlapping Allan deviation rests on
// ~1000 independent clusters, a relative standard error of about 1/√(2·1000) ≈ 2.2%; the
// tolerance is the 10% (measured: gyro 2.3%, accel 1.0% off).
TEST(Imu, AllanDeviationAtOneSecondMatchesTheNoiseDensity) {
  ImuParams p = mems_imu();
  for (InertialSensorParams* s : {&p.gyro, &p.accel}) {
    s->bias_random_walk = 0.0;
    s->resolution = 0.0;
  }
  const Series s = record(p, 1000.0, 11);
  const double tau0 = 1.0 / p.rate_hz;
  const double gyro = eval::allan_deviation(s.gyro, tau0, static_cast<int>(p.rate_hz));  // τ = 1 s
  const double accel = eval::allan_deviation(s.accel, tau0, static_cast<int>(p.rate_hz));
  std::printf("ADEV(1 s): gyro %.4g (N %.4g), accel %.4g (N %.4g)\n", gyro, p.gyro.noise_density, accel,
              p.accel.noise_density);
  EXPECT_NEAR(gyro / p.gyro.noise_density, 1.0, 0.1);
  EXPECT_NEAR(accel / p.accel.noise_density, 1.0, 0.1);
}

// Rate random walk only, 4000 s at 100 Hz: σ(τ) = K √(τ/3) at τ = 100 s. Only ~40
// independent clusters: a 25% tolerance (measured 9% off).
TEST(Imu, AllanDeviationFollowsTheBiasRandomWalk) {
  ImuParams p = mems_imu();
  p.rate_hz = 100.0;
  p.gyro.noise_density = 0.0;
  p.gyro.resolution = 0.0;
  const Series s = record(p, 4000.0, 12);
  const double tau = 100.0;
  const double adev = eval::allan_deviation(s.gyro, 1.0 / p.rate_hz, static_cast<int>(tau * p.rate_hz));
  const double expected = p.gyro.bias_random_walk * std::sqrt(tau / 3.0);
  std::printf("ADEV(100 s) %.4g, K sqrt(tau/3) %.4g\n", adev, expected);
  EXPECT_NEAR(adev / expected, 1.0, 0.25);
}

TEST(Imu, ScaleMisalignmentSaturationAndQuantisation) {
  ImuParams p;
  p.rate_hz = 100.0;
  p.gyro.scale_factor = Vec<3>{0.01, 0.0, 0.0};
  p.gyro.misalignment_rad = Vec<3>{0.0, 0.0, 0.002};  // couples x and y
  p.gyro.range = 5.0;
  p.accel.resolution = 0.01;
  Imu imu(p, 1);
  const ImuSample y = imu.measure(0.0, Vec<3>{1.0, 0.0, 7.0}, Vec<3>{0.123456, 0.0, 0.0});
  EXPECT_NEAR(y.gyro_radps.x(), 1.01, 1e-12);              // (1 + s) · 1
  EXPECT_NEAR(y.gyro_radps.y(), 0.002, 1e-12);             // misalignment from x
  EXPECT_DOUBLE_EQ(y.gyro_radps.z(), 5.0);                 // saturated
  EXPECT_NEAR(y.accel_mps2.x(), 0.12, 1e-12);              // quantised to 0.01
  EXPECT_NEAR(y.delta_angle_rad.x(), 1.01 * 0.01, 1e-12);  // y · Δt
}

TEST(Imu, SameSeedSameSamplesAndTurnOnBiasIsDrawnOnce) {
  const ImuParams p = mems_imu();
  const Series a = record(p, 1.0, 5), b = record(p, 1.0, 5), c = record(p, 1.0, 6);
  EXPECT_EQ(a.gyro, b.gyro);
  EXPECT_NE(a.gyro, c.gyro);
  Imu imu(p, 5);
  EXPECT_GT(imu.gyro_bias().norm(), 0.0);
}

}  // namespace test_imu
}  // namespace uavkf::sim
