// The INS smoother (nav/ins_smoother.hpp): its epochs chained over the IMU steps equal the
// plain RTS smoother run at every IMU step, and on a simulated flight the smoothed track is
// closer to the truth than the filtered one.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "ins_flight.hpp"
#include "uavkf/filters/rts_smoother.hpp"
#include "uavkf/nav/ins_replay.hpp"
#include "uavkf/nav/ins_smoother.hpp"

namespace uavkf::nav {
namespace test_ins_smoother {

using testing::figure_eight;

InsMechanisation mechanisation(const InsParams& p) {
  return {.gravity_mps2 = p.gravity_mps2,
          .gyro_noise_density = p.gyro_noise_density,
          .accel_noise_density = p.accel_noise_density,
          .gyro_bias_random_walk = p.gyro_bias_random_walk,
          .accel_bias_random_walk = p.accel_bias_random_walk,
          .baro_bias_random_walk = p.baro_bias_random_walk};
}

TEST(InsRtsSmoother, ChainedEpochsEqualThePerStepRtsSmoother) {
  // GIVEN 20 s of a simulated figure eight through the EKF on the INS mechanisation, GNSS
  // position (5 Hz) and barometer (50 Hz) fused, i.e. updates every 5th to 50th IMU step
  const FlightLog log = sim::simulate(figure_eight(3, 20.0));
  const InsParams p;
  InsEkf start(p);
  ASSERT_EQ(start.initialise(log.imu[0], &log.mag[0].field_b_gauss, log.gnss[0].p_n, 2.0), Status::Accepted);
  Gaussian<InsState> b = start.belief();
  Ekf<InsMechanisation> ekf(mechanisation(p));
  RtsSmoother<InsState> every_step;
  InsRtsSmoother<InsState> chained(p.gravity_mps2, true);
  every_step.start(b);
  chained.start(b, log.imu[0].t_s);
  std::vector<double> step_t{log.imu[0].t_s};
  std::size_t g = 0, baro = 0, updated_steps = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    ekf.model.delta_angle = s.delta_angle_rad;
    ekf.model.delta_velocity = s.delta_velocity_mps;
    CovOf<InsState> C;
    ASSERT_EQ(ekf.predict(b, s.dt_s, &C), Status::Accepted);
    const Gaussian<InsState> predicted = b;
    chained.predicted(s, b);
    const std::size_t fused_before = g + baro;
    for (; g < log.gnss.size() && log.gnss[g].t_s <= s.t_s + 1e-9; ++g)
      (void)ekf.update(b, GnssPosition{}, log.gnss[g].p_n, Mat<3, 3>::Identity() * 0.25);
    for (; baro < log.baro.size() && log.baro[baro].t_s <= s.t_s + 1e-9; ++baro)
      (void)ekf.update(b, BaroHeight{}, Vec<1>(log.baro[baro].altitude_m), Mat<1, 1>(0.25));
    updated_steps += g + baro > fused_before;
    every_step.add(predicted, C, b);
    chained.filtered(b, s.t_s);
    step_t.push_back(s.t_s);
  }
  // WHEN both smooth
  std::vector<Gaussian<InsState>> reference;
  std::vector<SmoothedEpoch<InsState>> epochs;
  ASSERT_EQ(every_step.smooth(reference), Status::Accepted);
  ASSERT_EQ(chained.smooth(epochs), Status::Accepted);
  // THEN the chained smoother keeps one epoch per updated step (the baro's 50 Hz of the IMU's
  // 250 Hz) and the start, and agrees with the per-step one there: mean to 1e-9 in the tangent
  // (m, m/s, rad, ...), covariance to 1e-9 of its largest entry (double round-off through
  // the 16×16 products and solves)
  EXPECT_EQ(epochs.size(), updated_steps + 1);
  EXPECT_LT(epochs.size(), log.imu.size() / 4);
  EXPECT_EQ(chained.segments(), 1);
  std::size_t step = 0;
  double worst_mean = 0.0, worst_cov = 0.0;
  for (const SmoothedEpoch<InsState>& e : epochs) {
    while (step_t[step] < e.t_s) ++step;
    ASSERT_EQ(step_t[step], e.t_s);
    const Gaussian<InsState>& r = reference[step];
    worst_mean = std::max(worst_mean, boxminus(e.belief.mean, r.mean).cwiseAbs().maxCoeff());
    worst_cov =
        std::max(worst_cov, (e.belief.cov - r.cov).cwiseAbs().maxCoeff() / r.cov.cwiseAbs().maxCoeff());
  }
  std::printf("largest difference: mean %.3g, covariance %.3g (relative)\n", worst_mean, worst_cov);
  EXPECT_LT(worst_mean, 1e-9);
  EXPECT_LT(worst_cov, 1e-9);
}

// Position (m) and attitude (deg) RMSE of a track against the truth at the truth's times.
struct TrackError {
  double position_m, attitude_deg;
};

TrackError error(const std::vector<InsTrackPoint>& track, const std::vector<TruthSample>& truth,
                 double from_s) {
  double sp = 0.0, sa = 0.0;
  int n = 0;
  std::size_t t = 0;
  for (const InsTrackPoint& p : track) {
    if (p.t_s < from_s) continue;
    while (t + 1 < truth.size() && truth[t].t_s < p.t_s - 1e-9) ++t;
    if (std::abs(truth[t].t_s - p.t_s) > 1e-9) continue;
    sp += (p.p_n - truth[t].p_n).squaredNorm();
    sa += so3::log<double>(Eigen::Quaterniond(truth[t].q_nb.conjugate() * p.q_nb)).squaredNorm();
    ++n;
  }
  return {std::sqrt(sp / n), std::sqrt(sa / n) * 180.0 / M_PI};
}

TEST(InsRtsSmoother, SmoothedReplayOfASimulatedFlightIsCloserToTheTruth) {
  // GIVEN a 60 s simulated figure eight replayed with the simulator's IMU noise
  const sim::SimulationConfig c = figure_eight(11, 60.0);
  const FlightLog log = sim::simulate(c);
  InsReplayOptions o;
  o.ins = InsParams{};
  o.aids = InsAids{};  // the sources' own defaults, not the replay's (GNSS height, fixed accuracy)
  o.ins.declination_rad = c.mag.declination_rad;
  o.smooth = true;
  // WHEN the track is smoothed
  const InsReplayResult r = replay_ins(log, o);
  // THEN from the first fix on (before it the position is unknown) the smoothed position and
  // attitude errors are below the filtered track's at the same epochs: measured 0.116 against
  // 0.139 m and 0.95 against 2.55 deg (seed 11); bounds at 0.9 and 0.5 of the filtered
  ASSERT_GT(r.first_gnss_fix_s, 0.0);
  std::vector<InsTrackPoint> filtered;
  std::size_t k = 0;
  for (const InsTrackPoint& e : r.smoothed_track) {
    while (r.track[k].t_s < e.t_s) ++k;
    filtered.push_back(r.track[k]);
  }
  const TrackError f = error(filtered, log.truth, r.first_gnss_fix_s + 1.0);
  const TrackError s = error(r.smoothed_track, log.truth, r.first_gnss_fix_s + 1.0);
  std::printf(
      "filtered: position %.3f m, attitude %.3f deg; smoothed: %.3f m, %.3f deg (%zu epochs, %d segments)\n",
      f.position_m, f.attitude_deg, s.position_m, s.attitude_deg, r.smoothed_track.size(),
      r.smoothing_segments);
  EXPECT_EQ(r.smoothing_segments, 2);  // the first fix resets the position
  EXPECT_LT(s.position_m, 0.9 * f.position_m);
  EXPECT_LT(s.attitude_deg, 0.5 * f.attitude_deg);
}

}  // namespace test_ins_smoother
}  // namespace uavkf::nav
