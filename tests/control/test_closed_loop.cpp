// Closed-loop flights (20 s, the simulator at 1 kHz): every law on the truth and on the INS in
// the loop, model errors, the wind feed-forward in gusts, the sliding mode's boundary layer,
// fault-tolerant flight after a rotor's loss. The INS feedback's horizon and output time
// constants were chosen on seed 1 of the gust flight (estimator_feedback.hpp); the figures
// asserted here come from other seeds. Bounds: about 1.3–1.5× the measured figure (quoted in
// each test), so a regression of the loop fails while seed-to-seed spread passes.
#include <stdexcept>

#include "gtest/gtest.h"
#include "uavkf/control/closed_loop_run.hpp"

namespace uavkf::control {
namespace test_closed_loop {

// A 3 m circle in 12 s at 3 m height in a 3.2 m/s mean wind with light Dryden turbulence,
// started on the reference.
sim::SimulationConfig circle_in_wind(std::uint64_t seed) {
  sim::SimulationConfig c;
  c.trajectory = sim::Circle{Vec3{0.0, 0.0, -3.0}, 3.0, 12.0, false};
  const sim::Reference start = sim::reference_at(c.trajectory, 0.0);
  c.initial.p_n = start.p_n;
  c.initial.v_n = start.v_n;
  c.wind.mean_n_mps = Vec3{3.0, 1.0, 0.0};
  c.wind.turbulence.wind_speed_20ft_mps = 7.7;
  c.duration_s = 20.0;
  c.seed = seed;
  return c;
}

// The same with three 1 − cosine gusts of 12 m/s, 10 m/s and 8 m/s peak, and RTK-grade GNSS
// (2 cm, 10 Hz), so that what the estimate costs the controller is small against the gusts.
sim::SimulationConfig gusts_rtk(std::uint64_t seed) {
  sim::SimulationConfig c = circle_in_wind(seed);
  c.wind.gusts = {{5.0, 2.0, Vec3{12.0, 0.0, 0.0}},
                  {10.0, 3.0, Vec3{0.0, -10.0, 2.0}},
                  {15.0, 1.5, Vec3{-8.0, 8.0, 0.0}}};
  c.gnss.horizontal_sigma_m = 0.02;
  c.gnss.vertical_sigma_m = 0.04;
  c.gnss.velocity_sigma_mps = 0.03;
  c.gnss.rate_hz = 10.0;
  return c;
}

ClosedLoopOptions options(ControlLaw law, FeedbackSource feedback) {
  ClosedLoopOptions o;
  o.law = law;
  o.feedback = feedback;
  return o;
}

bool same_truth(const FlightLog& a, const FlightLog& b) {
  if (a.truth.size() != b.truth.size() || a.imu.size() != b.imu.size()) return false;
  for (std::size_t i = 0; i < a.truth.size(); ++i)
    if (a.truth[i].p_n != b.truth[i].p_n || a.truth[i].q_nb.coeffs() != b.truth[i].q_nb.coeffs())
      return false;
  return true;
}

TEST(ClosedLoop, GivenTheDefaultLoopThenTheFlightIsTheOpenSimulatorsBitForBit) {
  sim::SimulationConfig c = circle_in_wind(4);
  c.duration_s = 5.0;
  const FlightLog open = sim::simulate(c);
  std::vector<sim::ControlSample> record;
  const FlightLog closed =
      sim::simulate(c, sim::ClosedLoop{.controller = nullptr, .feedback = nullptr, .record = &record});
  EXPECT_TRUE(same_truth(open, closed));
  // The PID handed over explicitly is the default one.
  sim::FlightController pid(sim::QuadrotorDynamics(c.vehicle), c.gains);
  EXPECT_TRUE(same_truth(open, sim::simulate(c, sim::ClosedLoop{.controller = &pid})));
  // One record per truth sample but the last, at its time, fed the truth.
  ASSERT_EQ(record.size() + 1, closed.truth.size());
  for (std::size_t i = 0; i < record.size(); ++i) {
    ASSERT_DOUBLE_EQ(record[i].t_s, closed.truth[i].t_s);
    ASSERT_EQ(record[i].fed_p_n, closed.truth[i].p_n);
  }
}

TEST(ClosedLoop, GivenTheSameSeedThenTheEstimatorInTheLoopFliesTheSameFlight) {
  sim::SimulationConfig c = circle_in_wind(5);
  c.duration_s = 6.0;
  const ClosedLoopRun a = fly_closed_loop(c, options(ControlLaw::Lqr, FeedbackSource::InsEkf));
  const ClosedLoopRun b = fly_closed_loop(c, options(ControlLaw::Lqr, FeedbackSource::InsEkf));
  EXPECT_TRUE(same_truth(a.log, b.log));
  EXPECT_EQ(a.metrics.tracking_rmse_m, b.metrics.tracking_rmse_m);
  c.seed = 6;
  EXPECT_FALSE(same_truth(a.log, fly_closed_loop(c, options(ControlLaw::Lqr, FeedbackSource::InsEkf)).log));
}

// Measured (seed 2): on the truth PID 0.090, LQR 0.076, sliding mode 0.087 m; on the EKF 0.40,
// 0.39, 0.40 m (the LQR on the UKF 0.38 m) with the estimate 0.33 m off the truth (GNSS σ 0.5 m
// horizontally): the estimator's error is the floor of the controller's.
TEST(ClosedLoop, EveryLawTracksACircleInWindOnTheTruthAndOnTheInsInTheLoop) {
  for (const ControlLaw law : {ControlLaw::CascadedPid, ControlLaw::Lqr, ControlLaw::SlidingMode}) {
    const ClosedLoopRun truth = fly_closed_loop(circle_in_wind(2), options(law, FeedbackSource::Truth));
    EXPECT_LT(truth.metrics.tracking_rmse_m, 0.13) << to_string(law);
    EXPECT_EQ(truth.metrics.estimate_rmse_m, 0.0) << to_string(law);
    const ClosedLoopRun ekf = fly_closed_loop(circle_in_wind(2), options(law, FeedbackSource::InsEkf));
    EXPECT_LT(ekf.metrics.tracking_rmse_m, 0.55) << to_string(law);
    EXPECT_LT(ekf.metrics.estimate_rmse_m, 0.45) << to_string(law);
    EXPECT_GT(ekf.metrics.tracking_rmse_m, truth.metrics.tracking_rmse_m) << to_string(law);
  }
  const ClosedLoopRun ukf =
      fly_closed_loop(circle_in_wind(2), options(ControlLaw::Lqr, FeedbackSource::InsUkf));
  EXPECT_LT(ukf.metrics.tracking_rmse_m, 0.55);
  const ClosedLoopRun ahrs =
      fly_closed_loop(circle_in_wind(2), options(ControlLaw::Lqr, FeedbackSource::Ahrs));
  // The AHRS alone (position and velocity the truth's): 0.104 m with its attitude 7.6° off —
  // its BROAD-tuned defaults trust the accelerometer's gravity little and the heading slowly.
  EXPECT_LT(ahrs.metrics.tracking_rmse_m, 0.16);
  EXPECT_LT(ahrs.metrics.estimate_attitude_rmse_deg, 10.0);
  EXPECT_EQ(ahrs.metrics.estimate_rmse_m, 0.0);
}

// The controller believes the vehicle 20% lighter or heavier (mass and inertia): the integral
// states take the thrust error. Measured (seed 2): 0.07 m either way.
TEST(ClosedLoop, GivenTwentyPercentModelErrorsThenTheLqrStillTracks) {
  for (const double scale : {0.8, 1.2}) {
    const sim::SimulationConfig c = circle_in_wind(2);
    ClosedLoopOptions o = options(ControlLaw::Lqr, FeedbackSource::Truth);
    sim::QuadrotorParams model = c.vehicle;
    model.mass_kg *= scale;
    model.inertia_kgm2 *= scale;
    o.model = model;
    EXPECT_LT(fly_closed_loop(c, o).metrics.tracking_rmse_m, 0.13) << "scale " << scale;
  }
}

// The survey's [26] headline, measured: what the EKF costs the LQR. With RTK-grade GNSS the
// estimate is ~2 cm off, and the LQR on it tracks within 1.5× of the LQR on the truth
// (measured 1.10× on seed 1, the tuning flight).
TEST(ClosedLoop, GivenRtkGnssThenTheLqrOnTheEkfIsWithinOneAndAHalfTimesTheLqrOnTheTruth) {
  for (const std::uint64_t seed : {2u, 3u}) {
    const double truth = fly_closed_loop(gusts_rtk(seed), options(ControlLaw::Lqr, FeedbackSource::Truth))
                             .metrics.tracking_rmse_m;
    const double ekf = fly_closed_loop(gusts_rtk(seed), options(ControlLaw::Lqr, FeedbackSource::InsEkf))
                           .metrics.tracking_rmse_m;
    EXPECT_LT(ekf, 1.5 * truth) << "seed " << seed << ": truth " << truth << " m, EKF " << ekf << " m";
  }
}

// The survey's [27], measured: the wind UKF's disturbance fed forward (on seed 1, the tuning
// flight: the LQR on the truth 0.086 → 0.030 m, on the EKF 0.095 → 0.060 m). Asserted on seed 2:
// at least 15% lower, the horizontal wind within 1.0 m/s (truth fed) and 1.6 m/s (EKF fed).
TEST(ClosedLoop, GivenGustsThenTheWindFeedForwardLowersTheTrackingError) {
  for (const FeedbackSource fb : {FeedbackSource::Truth, FeedbackSource::InsEkf}) {
    ClosedLoopOptions o = options(ControlLaw::Lqr, fb);
    const ClosedLoopRun plain = fly_closed_loop(gusts_rtk(2), o);
    o.wind_feed_forward = true;
    const ClosedLoopRun fed = fly_closed_loop(gusts_rtk(2), o);
    EXPECT_LT(fed.metrics.tracking_rmse_m, 0.85 * plain.metrics.tracking_rmse_m) << to_string(fb);
    EXPECT_LT(fed.metrics.wind_rmse_mps, fb == FeedbackSource::Truth ? 1.0 : 1.6) << to_string(fb);
    EXPECT_TRUE(std::isnan(plain.metrics.wind_rmse_mps));
    EXPECT_FALSE(fed.wind_track.empty());
  }
}

// The boundary layer against chattering: with φ → 0 the law is sign(s) and the rotor commands
// switch every step (measured: their RMS change between records 420 rad/s against 0.11 with
// φ = 0.6 rad/s), for no better tracking (0.104 against 0.087 m).
TEST(ClosedLoop, GivenTheSlidingModesBoundaryLayerThenTheRotorsDoNotChatter) {
  ClosedLoopOptions o = options(ControlLaw::SlidingMode, FeedbackSource::Truth);
  const ClosedLoopRun layer = fly_closed_loop(circle_in_wind(2), o);
  o.sliding_mode.boundary_layer = Vec3::Constant(1e-4);
  const ClosedLoopRun sign = fly_closed_loop(circle_in_wind(2), o);
  EXPECT_LT(layer.metrics.command_variation_radps, 0.01 * sign.metrics.command_variation_radps);
  EXPECT_LT(layer.metrics.tracking_rmse_m, sign.metrics.tracking_rmse_m);
}

// A rotor loses 30% of its effectiveness at 8 s in hover: the online estimate isolates it and
// the mixer is re-allocated (measured 0.136 s after the fault); the error in the second after
// the fault and after it is below that of the same flight without re-allocation (PID on the
// EKF: peak after 0.39 against 0.59 m).
TEST(ClosedLoop, GivenARotorsLossThenTheFaultTolerantFlightReallocatesWithinASecond) {
  sim::SimulationConfig c;
  c.trajectory = sim::Hover{Vec3{0.0, 0.0, -3.0}};
  c.initial.p_n = Vec3{0.0, 0.0, -3.0};
  c.duration_s = 16.0;
  c.seed = 3;
  c.actuator_faults.push_back({.rotor = 0, .start_s = 8.0, .end_s = 1e9, .effectiveness = 0.7});
  ClosedLoopOptions o = options(ControlLaw::CascadedPid, FeedbackSource::InsEkf);
  const ClosedLoopRun plain = fly_closed_loop(c, o);
  o.fault_tolerant = true;
  const ClosedLoopRun ftc = fly_closed_loop(c, o);
  ASSERT_EQ(ftc.rotor_alarms.size(), 1u);
  EXPECT_EQ(ftc.rotor_alarms[0].rotor, 0);
  EXPECT_GT(ftc.metrics.reallocated_at_s, 8.0);
  EXPECT_LT(ftc.metrics.reallocated_at_s, 9.0);
  EXPECT_TRUE(std::isnan(plain.metrics.reallocated_at_s));
  // Before the fault the two flights are the same flight.
  EXPECT_EQ(tracking_error(ftc, 2.0, 8.0).rmse_m, tracking_error(plain, 2.0, 8.0).rmse_m);
  EXPECT_LT(tracking_error(ftc, 8.0, 16.0).peak_m, tracking_error(plain, 8.0, 16.0).peak_m);
  EXPECT_LT(tracking_error(ftc, 9.0, 16.0).rmse_m, tracking_error(plain, 9.0, 16.0).rmse_m);
}

// The estimators are told the flight's declination: at 30° (the default place's is 2.9°) the
// attitude fed stays as good as at home (measured on this circle: the EKF's 1.7°, the AHRS's 6.7°).
TEST(ClosedLoop, GivenAnotherPlacesDeclinationThenTheEstimatorsInTheLoopAreToldIt) {
  sim::SimulationConfig c = circle_in_wind(2);
  c.mag.declination_rad = 30.0 * 3.14159265358979 / 180.0;
  const ClosedLoopRun ekf = fly_closed_loop(c, options(ControlLaw::Lqr, FeedbackSource::InsEkf));
  const ClosedLoopRun ahrs = fly_closed_loop(c, options(ControlLaw::Lqr, FeedbackSource::Ahrs));
  EXPECT_LT(ekf.metrics.estimate_attitude_rmse_deg, 3.0);
  EXPECT_LT(ahrs.metrics.estimate_attitude_rmse_deg, 10.0);
}

struct NanController final : sim::Controller {
  Vec4 command(const sim::ControlInput&) override { return Vec4::Constant(NAN); }
};

TEST(ClosedLoop, GivenAControllerThatCommandsNanThenTheFlightStopsWithAnError) {
  sim::SimulationConfig c = circle_in_wind(1);
  c.duration_s = 1.0;
  NanController bad;
  EXPECT_THROW(sim::simulate(c, sim::ClosedLoop{.controller = &bad}), sim::FlightDiverged);
}

TEST(WindDisturbanceUkf, GivenNonFiniteInputThenTheStepIsRefusedAndTheEstimateKept) {
  WindDisturbanceUkf ukf(sim::quadrotor_450mm());
  ImuSample s{0.004, 0.004, Vec3::Zero(), Vec3{0.0, 0.0, -9.8}, Vec3::Zero(), Vec3::Zero()};
  const Vec4 hover = Vec4::Constant(sim::QuadrotorDynamics(sim::quadrotor_450mm()).hover_rotor_speed());
  ASSERT_EQ(ukf.step(s, Eigen::Quaterniond::Identity(), hover, Vec3::Zero()), Status::Accepted);
  const Vec3 before = ukf.wind_n();
  s.accel_mps2.x() = NAN;
  EXPECT_EQ(ukf.step(s, Eigen::Quaterniond::Identity(), hover, Vec3::Zero()), Status::InvalidInput);
  s.accel_mps2.x() = 0.0;
  EXPECT_EQ(ukf.step(s, Eigen::Quaterniond::Identity(), hover, Vec3::Constant(NAN)), Status::InvalidInput);
  EXPECT_EQ(ukf.wind_n(), before);
}

}  // namespace test_closed_loop
}  // namespace uavkf::control
