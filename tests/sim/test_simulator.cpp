// A simulated flight end to end: every stream at its rate with the right timestamps, noise
// statistics as configured, the closed loop holding its reference, and reproducibility.
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "uavkf/sim/simulator.hpp"

namespace uavkf::sim {
namespace test_simulator {

SimulationConfig hover_config(double duration_s = 20.0) {
  SimulationConfig c;
  c.trajectory = Hover{Vec3{0.0, 0.0, -2.0}};
  c.initial.p_n = Vec3{0.0, 0.0, -2.0};
  c.duration_s = duration_s;
  return c;
}

TEST(Simulator, StreamsHaveTheirRatesAndGnssItsLatency) {
  SimulationConfig c = hover_config(10.0);
  c.gnss.rate_hz = 5.0;
  c.gnss.latency_s = 0.12;
  const FlightLog log = simulate(c);
  EXPECT_EQ(log.truth.size(), 1000u);  // 100 Hz for 10 s
  EXPECT_EQ(log.imu.size(), 2500u);    // 250 Hz
  EXPECT_EQ(log.gnss.size(), 50u);
  EXPECT_EQ(log.baro.size(), 500u);
  EXPECT_EQ(log.mag.size(), 1000u);
  EXPECT_EQ(log.motors.size(), log.truth.size());
  for (std::size_t k = 0; k < log.gnss.size(); ++k) {
    EXPECT_NEAR(log.gnss[k].t_s, 0.2 * static_cast<double>(k + 1), 1e-9);
    EXPECT_NEAR(log.gnss[k].t_received_s - log.gnss[k].t_s, 0.12, 1e-12);
  }
  for (std::size_t k = 1; k < log.imu.size(); ++k)
    ASSERT_NEAR(log.imu[k].t_s - log.imu[k - 1].t_s, log.imu[k].dt_s, 1e-9);
}

// 200 s of hover: GNSS position errors have the configured σ (1000 fixes: ±4.5% at 2σ of the
// sample σ, a 10% tolerance); the accelerometer reads −g along z_b up to its biases; the
// closed loop keeps the vehicle within centimetres of the setpoint.
TEST(Simulator, SensorNoiseAndTheClosedLoopAsConfigured) {
  const SimulationConfig c = hover_config(200.0);
  const FlightLog log = simulate(c);
  double sq_h = 0.0, sq_v = 0.0;
  std::size_t j = 0;
  for (const GnssSample& g : log.gnss) {
    while (j + 1 < log.truth.size() && log.truth[j].t_s < g.t_s - 1e-9) ++j;
    const Vec3 e = g.p_n - log.truth[j].p_n;
    sq_h += e.head<2>().squaredNorm() / 2.0;
    sq_v += e.z() * e.z();
  }
  const auto n = static_cast<double>(log.gnss.size());
  std::printf("GNSS sigma: horizontal %.3f m (%.3f), vertical %.3f m (%.3f)\n", std::sqrt(sq_h / n),
              c.gnss.horizontal_sigma_m, std::sqrt(sq_v / n), c.gnss.vertical_sigma_m);
  EXPECT_NEAR(std::sqrt(sq_h / n) / c.gnss.horizontal_sigma_m, 1.0, 0.1);
  EXPECT_NEAR(std::sqrt(sq_v / n) / c.gnss.vertical_sigma_m, 1.0, 0.1);

  Vec3 accel_mean = Vec3::Zero();
  for (const ImuSample& s : log.imu) accel_mean += s.accel_mps2 / static_cast<double>(log.imu.size());
  EXPECT_NEAR(accel_mean.z(), -c.vehicle.gravity_mps2, 4.0 * c.imu.accel.turn_on_bias_sigma + 0.1);
  double worst = 0.0;
  for (const TruthSample& s : log.truth) worst = std::max(worst, (s.p_n - Vec3{0, 0, -2}).norm());
  EXPECT_LT(worst, 0.05);  // sensor noise does not enter: the controller flies on truth
}

TEST(Simulator, MagnetometerReadsTheEarthFieldWhenLevelAndNorth) {
  SimulationConfig c = hover_config(1.0);
  c.mag.noise_sigma_gauss = 0.0;
  const FlightLog log = simulate(c);
  EXPECT_LT((log.mag.back().field_b_gauss - earth_field_n(c.mag)).norm(), 1e-3);
}

TEST(Simulator, SameSeedGivesABitIdenticalLog) {
  SimulationConfig c;
  c.trajectory = Circle{Vec3{0.0, 0.0, -2.0}, 2.0, 10.0};
  c.initial.p_n = Vec3{2.0, 0.0, -2.0};
  c.duration_s = 5.0;
  const FlightLog a = simulate(c), b = simulate(c);
  c.seed = 2;
  const FlightLog other = simulate(c);
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (std::size_t k = 0; k < a.imu.size(); ++k) {
    ASSERT_EQ(a.imu[k].gyro_radps, b.imu[k].gyro_radps);
    ASSERT_EQ(a.imu[k].accel_mps2, b.imu[k].accel_mps2);
  }
  for (std::size_t k = 0; k < a.gnss.size(); ++k) ASSERT_EQ(a.gnss[k].p_n, b.gnss[k].p_n);
  for (std::size_t k = 0; k < a.truth.size(); ++k) ASSERT_EQ(a.truth[k].p_n, b.truth[k].p_n);
  EXPECT_NE(a.imu.back().gyro_radps, other.imu.back().gyro_radps);
  EXPECT_EQ(a.truth.back().p_n, other.truth.back().p_n);  // the seed moves the sensors only
}

// The wind the vehicle flies in is the truth log's: the gust's 1-cosine shape exactly (no
// turbulence), and with light turbulence the wind varies about its mean while the closed
// loop still holds hover within half a metre.
TEST(Simulator, WindGustAndTurbulenceReachTheVehicle) {
  SimulationConfig c = hover_config(6.0);
  c.wind.mean_n_mps = Vec3{2.0, 0.0, 0.0};
  c.wind.gusts = {{.start_s = 2.0, .duration_s = 2.0, .amplitude_n_mps = Vec3{0.0, 3.0, 0.0}}};
  const FlightLog gusty = simulate(c);
  for (const TruthSample& s : gusty.truth) {
    const double t = s.t_s - 1e-3;  // the wind of the physics step that ended at t_s, from its start
    const double g = t >= 2.0 && t <= 4.0 ? 1.5 * (1.0 - std::cos(std::numbers::pi * (t - 2.0))) : 0.0;
    ASSERT_NEAR((s.wind_n - Vec3{2.0, g, 0.0}).norm(), 0.0, 1e-9) << s.t_s;
  }
  c.wind.gusts.clear();
  c.wind.turbulence.wind_speed_20ft_mps = 7.7;
  c.duration_s = 30.0;
  const FlightLog turbulent = simulate(c);
  double sq = 0.0, worst = 0.0;
  for (const TruthSample& s : turbulent.truth) {
    sq += (s.wind_n - c.wind.mean_n_mps).squaredNorm();
    worst = std::max(worst, (s.p_n - Vec3{0, 0, -2}).norm());
  }
  const double rms = std::sqrt(sq / static_cast<double>(turbulent.truth.size()));
  std::printf("light turbulence at 2 m: wind RMS %.2f m/s about the mean, worst hover error %.2f m\n", rms,
              worst);
  EXPECT_GT(rms, 0.3);
  EXPECT_LT(worst, 0.5);
}

TEST(Simulator, RejectsImpossibleRates) {
  SimulationConfig c = hover_config(1.0);
  c.imu.rate_hz = 2000.0;  // above the 1 kHz physics
  EXPECT_THROW(simulate(c), std::invalid_argument);
  c.imu.rate_hz = 400.0;  // 2.5 physics steps: jittered intervals
  EXPECT_THROW(simulate(c), std::invalid_argument);
}

// GIVEN durations that round to no physics step (or no truth row), to more than
// kMaxPhysicsSteps, or are not finite WHEN simulated THEN each is refused before anything is allocated (it
// used to return an empty log, which the CLI then dereferenced).
TEST(Simulator, RefusesFlightsOfNoStepOrTooManySteps) {
  for (const double duration_s : {1e-4, 4e-4, 1e6, 1e20, std::numeric_limits<double>::infinity(),
                                  std::numeric_limits<double>::quiet_NaN()}) {
    SCOPED_TRACE(duration_s);
    EXPECT_THROW(simulate(hover_config(duration_s)), std::invalid_argument);
  }
  SimulationConfig fast = hover_config(1.0);
  fast.physics_rate_hz = 1e9;  // a second at 1 GHz
  EXPECT_THROW(simulate(fast), std::invalid_argument);
  EXPECT_THROW(simulate(hover_config(5e-3)), std::invalid_argument);  // shorter than one 100 Hz truth row
  EXPECT_EQ(simulate(hover_config(1e-2)).truth.size(), 1u);
}

// GIVEN a flight within kMaxPhysicsSteps whose log would not fit in kMaxFlightLogBytes (a day
// at 1 kHz: 8.64e7 steps, ~5 GB of samples) WHEN checked THEN it is refused before it starts,
// with the log's size; an hour is accepted, and flight_log_bytes counts every stream.
TEST(Simulator, RefusesAFlightWhoseLogWouldExceedItsMemoryLimit) {
  const SimulationConfig day = hover_config(86'400.0);
  EXPECT_GT(flight_log_bytes(day), kMaxFlightLogBytes);
  try {
    check_flyable(day);
    ADD_FAILURE() << "a day-long flight at the default rates was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the flight's log would take"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(check_flyable(hover_config(3600.0)));
  const SimulationConfig second = hover_config(1.0);
  const FlightLog log = simulate(second);
  const double bytes =
      static_cast<double>(log.truth.size() * sizeof(TruthSample) + log.motors.size() * sizeof(MotorSample) +
                          log.imu.size() * sizeof(ImuSample) + log.gnss.size() * sizeof(GnssSample) +
                          log.baro.size() * sizeof(BaroSample) + log.mag.size() * sizeof(MagSample) +
                          log.range.size() * sizeof(RangeSample) + log.flow.size() * sizeof(FlowSample) +
                          log.uwb.size() * sizeof(UwbSample) + log.battery.size() * sizeof(BatterySample));
  EXPECT_NEAR(flight_log_bytes(second), bytes, 0.05 * bytes);  // the first samples of each stream
}

// GIVEN a vehicle whose state goes non-finite (a mass of 1e-300 kg; a 1e300 m/s mean wind)
// WHEN simulated THEN the simulator stops with an error naming the time instead of flying
// NaNs (the turbulence's series never ended on a NaN airspeed).
TEST(Simulator, StopsWhenTheStateIsNoLongerFinite) {
  const auto error_of = [](const SimulationConfig& c) -> std::string {
    try {
      static_cast<void>(simulate(c));
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  SimulationConfig light = hover_config(2.0);
  light.vehicle.mass_kg = 1e-300;
  EXPECT_NE(error_of(light).find("no longer finite at t = "), std::string::npos) << error_of(light);
  SimulationConfig windy = hover_config(2.0);
  windy.wind.mean_n_mps = Vec3{1e300, 0.0, 0.0};
  EXPECT_NE(error_of(windy).find("no longer finite at t = "), std::string::npos) << error_of(windy);
}

}  // namespace test_simulator
}  // namespace uavkf::sim
