// The aiding sensors beyond GNSS/baro/mag basics: range finder, optical flow, UWB, GNSS
// multipath, magnetic disturbances and per-sensor latency, each against its closed form or
// its configured statistics.
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "uavkf/sim/simulator.hpp"

namespace uavkf::sim {
namespace test_aiding_sensors {

SimulationConfig hover_at(double height_m, double duration_s) {
  SimulationConfig c;
  c.trajectory = Hover{Vec3{0.0, 0.0, -height_m}};
  c.initial.p_n = Vec3{0.0, 0.0, -height_m};
  c.duration_s = duration_s;
  return c;
}

Eigen::Quaterniond roll(double rad) { return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Vec3::UnitX())); }

TEST(RangeFinder, DistanceAlongTheTiltedAxis) {
  const Vec3 p{1.0, 2.0, -3.0};
  EXPECT_NEAR(*distance_to_ground(0.0, p, Eigen::Quaterniond::Identity()), 3.0, 1e-12);
  EXPECT_NEAR(*distance_to_ground(0.0, p, roll(0.3)), 3.0 / std::cos(0.3), 1e-12);
  EXPECT_NEAR(*distance_to_ground(-1.0, p, Eigen::Quaterniond::Identity()), 2.0, 1e-12);
  EXPECT_FALSE(distance_to_ground(0.0, p, roll(std::numbers::pi / 2 + 0.1)));  // looks up
}

// 100 s at 20 Hz: 2000 readings. Their σ within 10% of the configured one (the sample σ's
// standard error is 1.6% here), the dropout fraction within 4 standard errors of 2%.
TEST(RangeFinder, NoiseAndDropoutsAsConfigured) {
  const SimulationConfig c = hover_at(2.0, 100.0);
  const FlightLog log = simulate(c);
  double sq = 0.0;
  std::size_t j = 0;
  for (const RangeSample& r : log.range) {
    while (j + 1 < log.truth.size() && log.truth[j].t_s < r.t_s - 1e-9) ++j;
    const double d = *distance_to_ground(0.0, log.truth[j].p_n, log.truth[j].q_nb);
    sq += (r.range_m - d) * (r.range_m - d);
    EXPECT_EQ(r.t_received_s, r.t_s + c.range.latency_s);
  }
  const double n = static_cast<double>(log.range.size());
  const double lost = 1.0 - n / 2000.0;
  std::printf("range: sigma %.4f m (configured %.4f), lost %.3f (configured %.3f)\n", std::sqrt(sq / n),
              c.range.noise_sigma_m, lost, c.range.dropout_probability);
  EXPECT_NEAR(std::sqrt(sq / n) / c.range.noise_sigma_m, 1.0, 0.1);
  EXPECT_NEAR(lost, c.range.dropout_probability, 4.0 * std::sqrt(0.02 * 0.98 / 2000.0));
}

TEST(RangeFinder, NothingBeyondItsRange) {
  SimulationConfig c = hover_at(9.0, 2.0);  // above the 7 m sonar
  EXPECT_TRUE(simulate(c).range.empty());
  c.range.enabled = false;
  c.trajectory = Hover{Vec3{0.0, 0.0, -2.0}};
  c.initial.p_n = Vec3{0.0, 0.0, -2.0};
  EXPECT_TRUE(simulate(c).range.empty());
}

// The integrated flow against its closed form, noise off: forward flight at 1 m/s, 2 m up,
// level: LOS rate about y = −v_x/d = −0.5 rad/s; a pure roll rate is seen as rotation.
TEST(OpticalFlow, IntegratesLineOfSightRatePlusRotation) {
  OpticalFlowParams p;
  p.flow_noise_radps = 0.0;
  OpticalFlowSensor flow(p, 1);
  const Vec3 pos{0.0, 0.0, -2.0};
  for (int k = 0; k < 50; ++k)
    flow.integrate(0.001, pos, Vec3{1.0, 0.0, 0.0}, Eigen::Quaterniond::Identity(), Vec3{0.3, 0.0, 0.1});
  const FlowSample s = flow.measure(0.05);
  EXPECT_NEAR(s.dt_s, 0.05, 1e-15);
  EXPECT_NEAR(s.flow_rad.x(), 0.3 * 0.05, 1e-12);
  EXPECT_NEAR(s.flow_rad.y(), -0.5 * 0.05, 1e-12);
  EXPECT_NEAR((s.gyro_rad - Vec3{0.3, 0.0, 0.1} * 0.05).norm(), 0.0, 1e-12);
  EXPECT_EQ(s.quality, 1.0);
  // Facing east while moving north at 1 m/s: the body moves to its left (v_y = −1 m/s), and
  // the LOS rate about x is v_y/d = −0.5 rad/s.
  const Eigen::Quaterniond east(Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitZ()));
  for (int k = 0; k < 50; ++k) flow.integrate(0.001, pos, Vec3{1.0, 0.0, 0.0}, east, Vec3::Zero());
  EXPECT_NEAR(flow.measure(0.1).flow_rad.x(), -0.5 * 0.05, 1e-12);
  // Too high for texture: quality 0, only the rotation remains.
  for (int k = 0; k < 50; ++k)
    flow.integrate(0.001, Vec3{0, 0, -30}, Vec3{1, 0, 0}, Eigen::Quaterniond::Identity(), Vec3{0.2, 0, 0});
  const FlowSample high = flow.measure(0.15);
  EXPECT_EQ(high.quality, 0.0);
  EXPECT_NEAR((high.flow_rad - Vec<2>{0.2 * 0.05, 0.0}).norm(), 0.0, 1e-12);
}

// In a simulated circle (2 m radius, 10 s: 1.26 m/s), flow − gyro over d equals the truth's
// body velocity: the RMS of the difference is the configured rate noise · d (σ of a mean
// rate over an interval), within 15% (≈ 1500 samples; the truth is interpolated at 100 Hz
// against the sensor's 1 kHz integration, which adds a small part).
TEST(OpticalFlow, CompensatedFlowGivesTheBodyVelocityInFlight) {
  SimulationConfig c;
  c.trajectory = Circle{Vec3{0.0, 0.0, -2.0}, 2.0, 10.0};
  c.initial.p_n = Vec3{2.0, 0.0, -2.0};
  c.duration_s = 80.0;
  const FlightLog log = simulate(c);
  double sq = 0.0;
  std::size_t j = 0, n = 0;
  for (const FlowSample& f : log.flow) {
    if (f.t_s < 10.0) continue;  // settled on the circle
    while (j + 1 < log.truth.size() && log.truth[j].t_s < f.t_s - f.dt_s / 2 - 1e-9) ++j;
    const TruthSample& x = log.truth[j];
    const double d = *distance_to_ground(0.0, x.p_n, x.q_nb);
    const Vec3 v_b = x.q_nb.conjugate() * x.v_n;
    const Vec<2> los = (f.flow_rad - f.gyro_rad.head<2>()) / f.dt_s;
    sq += (los - Vec<2>{v_b.y(), -v_b.x()} / d).squaredNorm() / 2.0;
    ++n;
  }
  const double rms = std::sqrt(sq / static_cast<double>(n));
  std::printf("flow: LOS-rate error RMS %.4f rad/s (noise %.4f)\n", rms, c.flow.flow_noise_radps);
  EXPECT_NEAR(rms / c.flow.flow_noise_radps, 1.0, 0.15);
}

// Four anchors in turn; errors with the configured σ and, with NLOS, a positive mean of
// probability × mean bias (2000 ranges: standard error of the mean ≈ 0.01 m).
TEST(Uwb, RangesToEachAnchorInTurnWithNlosBias) {
  SimulationConfig c = hover_at(1.5, 100.0);
  c.uwb.enabled = true;
  c.uwb.anchors = {
      {10, Vec3{4, 4, 0}}, {11, Vec3{-4, 4, -2.5}}, {12, Vec3{-4, -4, 0}}, {13, Vec3{4, -4, -2.5}}};
  auto errors = [&](const FlightLog& log, double& mean, double& sigma) {
    double s = 0.0, sq = 0.0;
    std::size_t j = 0;
    for (std::size_t k = 0; k < log.uwb.size(); ++k) {
      const UwbSample& u = log.uwb[k];
      EXPECT_EQ(u.anchor, 10 + static_cast<int>(k % 4));
      while (j + 1 < log.truth.size() && log.truth[j].t_s < u.t_s - 1e-9) ++j;
      const double e = u.range_m - (log.truth[j].p_n - c.uwb.anchors[k % 4].p_n).norm();
      s += e;
      sq += e * e;
    }
    const double n = static_cast<double>(log.uwb.size());
    mean = s / n;
    sigma = std::sqrt(sq / n - mean * mean);
  };
  double mean, sigma;
  const FlightLog los = simulate(c);
  ASSERT_EQ(los.uwb.size(), 2000u);
  ASSERT_EQ(los.uwb_anchors.size(), 4u);
  errors(los, mean, sigma);
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(sigma / c.uwb.noise_sigma_m, 1.0, 0.1);
  c.uwb.nlos_probability = 0.2;
  errors(simulate(c), mean, sigma);
  std::printf("uwb: NLOS mean error %.3f m (expected %.3f)\n", mean, 0.2 * c.uwb.nlos_bias_mean_m);
  EXPECT_NEAR(mean, 0.2 * c.uwb.nlos_bias_mean_m, 0.03);
}

// 10% multipath fixes with σ = 5 m: the fraction of horizontal errors above 2.5 m (5σ of the
// 0.5 m receiver noise; a clean fix exceeds it with probability e^-12.5 ≈ 4e-6) is the share
// of multipath fixes that land beyond 2.5 m: 0.1 · e^(−2.5²/(2·5²)) = 0.088, ±3 standard errors.
TEST(Gnss, MultipathOutliersAtTheConfiguredRate) {
  SimulationConfig c = hover_at(2.0, 200.0);
  c.gnss.multipath_probability = 0.1;
  const FlightLog log = simulate(c);
  std::size_t j = 0, far = 0;
  for (const GnssSample& g : log.gnss) {
    while (j + 1 < log.truth.size() && log.truth[j].t_s < g.t_s - 1e-9) ++j;
    if ((g.p_n - log.truth[j].p_n).head<2>().norm() > 2.5) ++far;
    EXPECT_EQ(g.horizontal_accuracy_m, c.gnss.horizontal_sigma_m);  // the receiver cannot tell
  }
  const double share = static_cast<double>(far) / static_cast<double>(log.gnss.size());
  const double expected = 0.1 * std::exp(-2.5 * 2.5 / (2.0 * 25.0));
  std::printf("gnss: %.3f of fixes beyond 2.5 m (expected %.3f)\n", share, expected);
  EXPECT_NEAR(share, expected, 3.0 * std::sqrt(expected * (1 - expected) / 1000.0));
}

// On the dipole's axis B = μ₀/(4π) · 2m/r³; across it −m/r³ (Jackson eq. 5.56).
TEST(Magnetometer, DipoleDisturbanceClosedForm) {
  const MagneticDipole d{Vec3{1.0, 0.0, 0.0}, Vec3{0.0, 0.0, 2.0}};
  const Vec3 on_axis = dipole_field_n(d, Vec3{1.0, 0.0, 0.5});
  EXPECT_NEAR((on_axis - Vec3{0, 0, 1e-3 * 2 * 2.0 / 0.125}).norm(), 0.0, 1e-15);
  const Vec3 across = dipole_field_n(d, Vec3{1.0, 0.5, 0.0});
  EXPECT_NEAR((across - Vec3{0, 0, -1e-3 * 2.0 / 0.125}).norm(), 0.0, 1e-15);
  // In the simulator the disturbance adds exactly its field, rotated into the body.
  SimulationConfig c = hover_at(2.0, 1.0);
  c.mag.noise_sigma_gauss = 0.0;
  const FlightLog clean = simulate(c);
  c.mag.disturbances = {{Vec3{0.0, 0.5, -2.0}, Vec3{0.0, 0.0, 1.0}}};
  const FlightLog disturbed = simulate(c);
  const TruthSample& x = disturbed.truth.back();
  const Vec3 extra = x.q_nb.conjugate() * dipole_field_n(c.mag.disturbances[0], x.p_n);
  EXPECT_GT(extra.norm(), 0.005);  // a magnet half a metre away: ≈ 1.6% of the Earth field
  EXPECT_NEAR((disturbed.mag.back().field_b_gauss - clean.mag.back().field_b_gauss - extra).norm(), 0.0,
              1e-6);
}

TEST(Simulator, EveryAidingSensorStampsItsLatency) {
  SimulationConfig c = hover_at(2.0, 2.0);
  c.baro.latency_s = 0.02;
  c.mag.latency_s = 0.01;
  c.range.latency_s = 0.03;
  c.flow.latency_s = 0.04;
  c.uwb.enabled = true;
  c.uwb.latency_s = 0.005;
  c.uwb.anchors = {{0, Vec3{3, 0, 0}}};
  const FlightLog log = simulate(c);
  ASSERT_FALSE(log.baro.empty() || log.mag.empty() || log.range.empty() || log.flow.empty() ||
               log.uwb.empty());
  for (const auto& s : log.baro) ASSERT_NEAR(s.t_received_s - s.t_s, 0.02, 1e-12);
  for (const auto& s : log.mag) ASSERT_NEAR(s.t_received_s - s.t_s, 0.01, 1e-12);
  for (const auto& s : log.range) ASSERT_NEAR(s.t_received_s - s.t_s, 0.03, 1e-12);
  for (const auto& s : log.flow) ASSERT_NEAR(s.t_received_s - s.t_s, 0.04, 1e-12);
  for (const auto& s : log.uwb) ASSERT_NEAR(s.t_received_s - s.t_s, 0.005, 1e-12);
  EXPECT_EQ(log.flow.size(), 40u);  // 20 Hz
  EXPECT_NEAR(log.flow[3].t_s - log.flow[2].t_s, log.flow[3].dt_s, 1e-12);
}

}  // namespace test_aiding_sensors
}  // namespace uavkf::sim
