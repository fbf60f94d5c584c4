// Faults switch at their configured times and do exactly what they say: each test flies the
// same seeded scenario with and without the fault and compares stream by stream (a fault has
// its own random stream, so outside its window the faulted log equals the clean one).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "uavkf/sim/simulator.hpp"

namespace uavkf::sim {
namespace test_faults {

SimulationConfig scenario() {
  SimulationConfig c;
  c.trajectory = Hover{Vec3{0.0, 0.0, -2.0}};
  c.initial.p_n = Vec3{0.0, 0.0, -2.0};
  c.duration_s = 8.0;
  c.seed = 3;
  return c;
}

FlightLog with_fault(SensorFault f) {
  SimulationConfig c = scenario();
  c.sensor_faults.push_back(f);
  return simulate(c);
}

TEST(Faults, GnssOutageRemovesExactlyTheWindow) {
  // GIVEN a GNSS outage from 3 s to 6 s
  const FlightLog clean = simulate(scenario());
  const FlightLog faulted = with_fault(
      {.channel = SensorChannel::Gnss, .kind = SensorFaultKind::Dropout, .start_s = 3.0, .end_s = 6.0});
  // THEN no fix is valid inside it, and every other fix is the clean one
  std::size_t j = 0;
  for (const GnssSample& g : clean.gnss) {
    if (g.t_s >= 3.0 && g.t_s < 6.0) continue;
    ASSERT_LT(j, faulted.gnss.size());
    EXPECT_EQ(faulted.gnss[j].t_s, g.t_s);
    EXPECT_EQ(faulted.gnss[j].p_n, g.p_n);
    ++j;
  }
  EXPECT_EQ(j, faulted.gnss.size());
  EXPECT_EQ(clean.gnss.size() - faulted.gnss.size(), 15u);  // 3 s at 5 Hz
}

TEST(Faults, BiasStepDriftStuckAndSpikeActFromTheirStartTime) {
  const FlightLog clean = simulate(scenario());
  // Barometer +5 m from 4 s.
  const FlightLog baro = with_fault({.channel = SensorChannel::Baro,
                                     .kind = SensorFaultKind::BiasStep,
                                     .start_s = 4.0,
                                     .magnitude = Vec3{5.0, 0.0, 0.0}});
  ASSERT_EQ(baro.baro.size(), clean.baro.size());
  for (std::size_t k = 0; k < clean.baro.size(); ++k) {
    const double expected = clean.baro[k].altitude_m + (clean.baro[k].t_s >= 4.0 ? 5.0 : 0.0);
    EXPECT_DOUBLE_EQ(baro.baro[k].altitude_m, expected) << "t = " << clean.baro[k].t_s;
  }
  // Gyro drift of 0.01 rad/s per second on x from 2 s.
  const FlightLog drift = with_fault({.channel = SensorChannel::Gyro,
                                      .kind = SensorFaultKind::Drift,
                                      .start_s = 2.0,
                                      .magnitude = Vec3{0.01, 0.0, 0.0}});
  for (std::size_t k = 0; k < clean.imu.size(); ++k) {
    const double t = clean.imu[k].t_s;
    EXPECT_NEAR(drift.imu[k].gyro_radps.x() - clean.imu[k].gyro_radps.x(), t >= 2.0 ? 0.01 * (t - 2.0) : 0.0,
                1e-12);
  }
  // Magnetometer stuck from 2 s: every later sample is the last one before 2 s.
  const FlightLog stuck =
      with_fault({.channel = SensorChannel::Mag, .kind = SensorFaultKind::Stuck, .start_s = 2.0});
  Vec3 last = Vec3::Zero();
  for (std::size_t k = 0; k < clean.mag.size(); ++k) {
    if (clean.mag[k].t_s < 2.0) {
      last = clean.mag[k].field_b_gauss;
      EXPECT_EQ(stuck.mag[k].field_b_gauss, last);
    } else {
      EXPECT_EQ(stuck.mag[k].field_b_gauss, last);
    }
  }
  // Accelerometer spikes of 3 m/s² on every sample between 1 s and 1.5 s.
  const FlightLog spikes = with_fault({.channel = SensorChannel::Accel,
                                       .kind = SensorFaultKind::Spike,
                                       .start_s = 1.0,
                                       .end_s = 1.5,
                                       .magnitude = Vec3::Constant(3.0),
                                       .probability = 1.0});
  for (std::size_t k = 0; k < clean.imu.size(); ++k) {
    const Vec3 d = spikes.imu[k].accel_mps2 - clean.imu[k].accel_mps2;
    const double t = clean.imu[k].t_s;
    EXPECT_NEAR(d.cwiseAbs().maxCoeff(), (t >= 1.0 && t < 1.5) ? 3.0 : 0.0, 1e-9);
  }
}

TEST(Faults, RandomDropoutsAndNoiseIncreaseHaveTheirStatistics) {
  const FlightLog clean = simulate(scenario());
  // 30% of the magnetometer samples lost at random over the whole flight (800 samples:
  // the fraction's σ is 1.6%, a 5% tolerance).
  const FlightLog lossy =
      with_fault({.channel = SensorChannel::Mag, .kind = SensorFaultKind::Dropout, .probability = 0.3});
  const double lost = 1.0 - static_cast<double>(lossy.mag.size()) / clean.mag.size();
  EXPECT_NEAR(lost, 0.3, 0.05);
  // Extra GNSS noise of 2 m per axis: the difference to the clean fixes has σ = 2 m
  // (40 fixes × 3 axes: ±13% at 2σ, a 20% tolerance).
  const FlightLog noisy = with_fault({.channel = SensorChannel::Gnss,
                                      .kind = SensorFaultKind::NoiseIncrease,
                                      .magnitude = Vec3::Constant(2.0)});
  double sq = 0.0;
  for (std::size_t k = 0; k < clean.gnss.size(); ++k)
    sq += (noisy.gnss[k].p_n - clean.gnss[k].p_n).squaredNorm();
  const double sigma = std::sqrt(sq / (3.0 * clean.gnss.size()));
  std::printf("dropout fraction %.3f, extra GNSS noise sigma %.3f m\n", lost, sigma);
  EXPECT_NEAR(sigma, 2.0, 0.4);
}

TEST(Faults, ActuatorLossOfEffectivenessAndStuckMotor) {
  const FlightLog clean = simulate(scenario());
  // GIVEN rotor 0 loses 30% of its effectiveness at 2 s
  SimulationConfig c = scenario();
  c.actuator_faults.push_back({.rotor = 0, .start_s = 2.0, .effectiveness = 0.7});
  const FlightLog loe = simulate(c);
  // THEN the flight is unchanged before 2 s, and the controller holds the hover after it
  double worst_after = 0.0;
  for (std::size_t k = 0; k < clean.truth.size(); ++k) {
    if (clean.truth[k].t_s < 2.0) {
      EXPECT_EQ(loe.truth[k].p_n, clean.truth[k].p_n);
    } else {
      worst_after = std::max(worst_after, (loe.truth[k].p_n - Vec3{0.0, 0.0, -2.0}).norm());
    }
  }
  std::printf("30%% loss of rotor 0: worst hover error %.3f m\n", worst_after);
  EXPECT_GT(worst_after, 1e-3);  // the fault is felt
  EXPECT_LT(worst_after, 0.5);
  // GIVEN rotor 2 stuck from 3 s to 3.5 s THEN its speed holds its 3 s value in the window
  c = scenario();
  c.actuator_faults.push_back({.rotor = 2, .start_s = 3.0, .end_s = 3.5, .stuck = true});
  const FlightLog stuck = simulate(c);
  double held = -1.0;
  for (const MotorSample& m : stuck.motors) {
    if (m.t_s <= 3.0 || m.t_s >= 3.5) continue;
    if (held < 0.0) held = m.speed_radps(2);
    EXPECT_NEAR(m.speed_radps(2), held, 1e-6 * held) << "t = " << m.t_s;
  }
  EXPECT_GT(held, 0.0);
}

TEST(Faults, BadFaultsAreRejected) {
  SimulationConfig c = scenario();
  c.sensor_faults.push_back({.start_s = 5.0, .end_s = 4.0});
  EXPECT_THROW(simulate(c), std::invalid_argument);
  c = scenario();
  c.actuator_faults.push_back({.rotor = 4});
  EXPECT_THROW(simulate(c), std::invalid_argument);
  c = scenario();  // a unit the vehicle does not have, a unit on a sensor that has none
  c.imu_units = 2;
  c.sensor_faults.push_back({.channel = SensorChannel::Gyro, .kind = SensorFaultKind::BiasStep, .unit = 2});
  EXPECT_THROW(simulate(c), std::invalid_argument);
  c.sensor_faults = {{.channel = SensorChannel::Gnss, .kind = SensorFaultKind::BiasStep, .unit = 1}};
  EXPECT_THROW(simulate(c), std::invalid_argument);
  c.sensor_faults.clear();
  c.imu_units = 0;
  EXPECT_THROW(simulate(c), std::invalid_argument);
}

TEST(Faults, GivenRedundantUnitsThenUnitZeroIsTheSingleUnitAndAFaultHitsOnlyItsUnit) {
  // GIVEN the scenario flown with one inertial unit, and with three and a gyro bias step on unit 1
  const FlightLog one = simulate(scenario());
  SimulationConfig c = scenario();
  c.imu_units = 3;
  const Vec3 step(0.05, 0.0, -0.02);
  c.sensor_faults.push_back({.channel = SensorChannel::Gyro,
                             .kind = SensorFaultKind::BiasStep,
                             .start_s = 4.0,
                             .magnitude = step,
                             .unit = 1});
  const FlightLog three = simulate(c);
  // THEN unit 0 and every other stream are bit-identical to the one-unit flight (existing logs
  // do not change)
  ASSERT_EQ(three.imu.size(), one.imu.size());
  for (std::size_t k = 0; k < one.imu.size(); ++k) {
    EXPECT_EQ(three.imu[k].gyro_radps, one.imu[k].gyro_radps);
    EXPECT_EQ(three.imu[k].accel_mps2, one.imu[k].accel_mps2);
  }
  ASSERT_EQ(three.mag.size(), one.mag.size());
  for (std::size_t k = 0; k < one.mag.size(); ++k)
    EXPECT_EQ(three.mag[k].field_b_gauss, one.mag[k].field_b_gauss);
  ASSERT_EQ(three.gnss.size(), one.gnss.size());
  EXPECT_EQ(three.gnss.back().p_n, one.gnss.back().p_n);
  EXPECT_TRUE(one.redundant_imu.empty());
  // AND units 1 and 2 sample at the same times with their own errors (turn-on biases of
  // 0.5 deg/s: their gyros differ from unit 0's by far more than the 1.4e-3 rad/s noise)
  ASSERT_EQ(three.redundant_imu.size(), 2u);
  ASSERT_EQ(three.redundant_mag.size(), 2u);
  const auto mean_gyro = [](const std::vector<ImuSample>& s, double from_s, double to_s) {
    Vec3 sum = Vec3::Zero();
    int n = 0;
    for (const ImuSample& x : s)
      if (x.t_s >= from_s && x.t_s < to_s) sum += x.gyro_radps, ++n;
    return Vec3(sum / n);
  };
  for (const auto& unit : three.redundant_imu) {
    ASSERT_EQ(unit.size(), one.imu.size());
    EXPECT_EQ(unit.back().t_s, one.imu.back().t_s);
    EXPECT_NE(unit.front().gyro_radps, one.imu.front().gyro_radps);
  }
  EXPECT_EQ(three.redundant_mag[0].size(), one.mag.size());
  EXPECT_NE(three.redundant_mag[0].front().field_b_gauss, one.mag.front().field_b_gauss);
  // AND the fault shifts unit 1's mean gyro by the step (the window means' noise 1.4e-3/sqrt(500)
  // and the bias walk over 4 s, 3e-5 * 2: within 1e-3), and unit 2's by nothing
  const Vec3 shift1 =
      mean_gyro(three.redundant_imu[0], 4.0, 6.0) - mean_gyro(three.redundant_imu[0], 2.0, 4.0);
  const Vec3 shift0 = mean_gyro(three.imu, 4.0, 6.0) - mean_gyro(three.imu, 2.0, 4.0);
  const Vec3 shift2 =
      mean_gyro(three.redundant_imu[1], 4.0, 6.0) - mean_gyro(three.redundant_imu[1], 2.0, 4.0);
  EXPECT_LT((shift1 - shift0 - step).norm(), 1e-3);
  EXPECT_LT((shift2 - shift0).norm(), 1e-3);
}

}  // namespace test_faults
}  // namespace uavkf::sim
