// The INS over the real flight of ../shared/data/px4_replay_optical_flow (327 s, GNSS from
// 203 s, range finder and optical flow): the figures the issue compares with PX4-ECL run over
// the same flight with default settings — GNSS horizontal position innovation RMS 2.61 m,
// velocity 0.70 m/s, normalised innovation RMS ≈ 0.25, and after a 20 s GNSS outage from
// 267 s an error of 27.7 m when the fixes return (10.5 m with optical flow). Skips without
// the data.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/io/px4_replay_csv.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::nav {
namespace test_ins_replay {

namespace fs = std::filesystem;

const fs::path kData = UAVKF_PX4_REPLAY_DIR;

class RealFlight : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (fs::is_directory(kData)) log_ = new FlightLog(io::read_px4_replay_csv(kData).log);
  }
  static void TearDownTestSuite() {
    delete log_;
    log_ = nullptr;
  }
  void SetUp() override {
    if (!log_)
      GTEST_SKIP() << kData << " not found (PX4 ecl's EKF replay sample data, see ../shared/data/README.md)";
  }
  static const FlightLog& log() { return *log_; }

 private:
  static inline FlightLog* log_ = nullptr;
};

void print(const InsReplayResult& r) {
  for (const InnovationStats& s : r.sensors)
    if (s.samples)
      std::printf("  %-14s %5d samples: innovation RMS %.3f, normalised %.3f, test ratio < 1 for %.1f%%\n",
                  s.sensor.c_str(), s.samples, s.innovation_rms(), s.normalised_innovation_rms(),
                  100.0 * s.fraction_test_ratio_below_1());
}

// The whole flight with every sensor and the defaults (PX4 EKF2's noise, the receiver's
// accuracy scale learned from the innovations):
// - GNSS innovations tighter than ECL's: position RMS below 2.61 m (measured 2.38), velocity
//   below 0.70 m/s (0.335);
// - consistent, not four times too cautious: normalised innovation RMS of GNSS position and
//   velocity within [0.7, 1.3] (0.82, 0.82); without the learned scale (the reported
//   accuracies as R) they are 0.46 and 0.22, ECL's ≈ 0.25. The learned scale matches the
//   innovations to S by construction (covariance matching), so near 1 is what it aims at:
//   the independent evidence is the test ratios and the other sensors' statistics;
// - test ratios below 1 for ≥ 99% of the GNSS, baro, range and flow rows, ≥ 98% of the mag
//   headings (98.4%; the rest are the gate's 3σ doing its job on a real magnetometer).
TEST_F(RealFlight, InnovationsTighterThanPx4EclAndConsistent) {
  const InsReplayResult r = replay_ins(log());
  print(r);
  EXPECT_NEAR(r.first_gnss_fix_s, 203.0, 0.5);
  const InnovationStats &pos = *r.find("gnss position"), &vel = *r.find("gnss velocity");
  EXPECT_LT(pos.innovation_rms(), 2.61);
  EXPECT_LT(vel.innovation_rms(), 0.70);
  for (const InnovationStats* s : {&pos, &vel}) {
    EXPECT_GT(s->normalised_innovation_rms(), 0.7) << s->sensor;
    EXPECT_LT(s->normalised_innovation_rms(), 1.3) << s->sensor;
  }
  for (const char* name : {"gnss position", "gnss velocity", "baro", "range", "flow"}) {
    EXPECT_GT(r.find(name)->accepted, 0) << name;
    EXPECT_GE(r.find(name)->fraction_test_ratio_below_1(), 0.99) << name;
  }
  EXPECT_GE(r.find("mag")->fraction_test_ratio_below_1(), 0.98);
  InsReplayOptions fixed;
  fixed.aids.get<GnssAid>().params.accuracy_adaptive = false;
  const InsReplayResult reported = replay_ins(log(), fixed);
  std::printf("with the reported accuracies as R: normalised GNSS position %.3f, velocity %.3f\n",
              reported.find("gnss position")->normalised_innovation_rms(),
              reported.find("gnss velocity")->normalised_innovation_rms());
  EXPECT_LT(reported.find("gnss velocity")->normalised_innovation_rms(), 0.5);
}

// The 24-state INS (three-axis magnetometer with field states, wind from drag) over the same
// flight, with the magnetic declination at the set's reference point (−38°, 145°), about
// 11.5° east (0 / 5 / 15 / 20° give 2.31 / 2.28 / 2.32 / 2.39 m position innovation RMS,
// printed by `uavkf replay ... --mag-wind --declination D`):
// - GNSS innovations below ECL's (measured 2.29 m, 0.336 m/s) and below the 16-state INS's
//   with the same declination (2.32 m);
// - test ratios below 1 for ≥ 99% of the three-axis magnetometer rows (99.9%) and of the
//   drag rows (100%); the field state's declination ends at 11.1°.
TEST_F(RealFlight, MagneticFieldAndWindStates) {
  InsReplayOptions o;
  o.mag_wind_states = true;
  o.ins.declination_rad = 11.5 * M_PI / 180.0;
  const InsReplayResult r = replay_ins(log(), o);
  print(r);
  o.mag_wind_states = false;
  const InsReplayResult heading = replay_ins(log(), o);
  const Vec<2> wind = r.track_wind_ne.back();
  std::printf("24-state: wind at the end %.2f, %.2f m/s; Earth-field declination %.1f deg\n", wind(0),
              wind(1), std::atan2(r.earth_field_n.y(), r.earth_field_n.x()) * 180.0 / M_PI);
  EXPECT_LT(r.find("gnss position")->innovation_rms(), 2.61);
  EXPECT_LT(r.find("gnss velocity")->innovation_rms(), 0.70);
  EXPECT_LT(r.find("gnss position")->innovation_rms(), heading.find("gnss position")->innovation_rms());
  EXPECT_EQ(r.find("mag")->samples, 0);  // the heading is not fused beside the field
  for (const char* name : {"mag field", "drag"}) {
    EXPECT_GT(r.find(name)->accepted, 0) << name;
    EXPECT_GE(r.find(name)->fraction_test_ratio_below_1(), 0.99) << name;
  }
  EXPECT_TRUE(wind.allFinite());
  EXPECT_TRUE(heading.track_wind_ne.empty());
}

// GIVEN the fixes cut out for 20 s from 267 s (as ECL's figure)
// WHEN the INS bridges the gap on the IMU, baro, mag, range finder and optical flow
// THEN the first fix after it is 8.8 m from the estimate (ECL: 10.5 m with flow) — bounded
//      here below 10.5 m; without flow (IMU, baro, mag) 14.6 m, below ECL's 27.7 m — and the
//      estimate drifted 3.8 m from the replay with every fix (13.4 m without flow; printed by
//      `uavkf replay ... --gnss-outage 267 20 [--no-flow]`, not asserted here).
TEST_F(RealFlight, TwentySecondOutageBridgedBetterThanPx4Ecl) {
  InsReplayOptions o;
  o.gnss_outages.push_back({267.0, 287.0});
  const InsReplayResult with_flow = replay_ins(log(), o);
  o.use_flow = false;
  const InsReplayResult without_flow = replay_ins(log(), o);
  ASSERT_EQ(with_flow.outage_returns.size(), 1u);
  const OutageReturn &a = with_flow.outage_returns[0], &b = without_flow.outage_returns[0];
  std::printf(
      "20 s outage from 267 s: first fix after it %.1f m from the estimate with flow, %.1f m without\n",
      a.horizontal_innovation_m, b.horizontal_innovation_m);
  EXPECT_NEAR(a.fix_s, 287.0, 0.3);
  EXPECT_LT(a.horizontal_innovation_m, 10.5);
  EXPECT_LT(b.horizontal_innovation_m, 27.7);
}

// The reader turns the set's line-of-sight rate round into PX4's current convention
// (io/px4_replay_csv.hpp). Fused as logged, the flow innovations are 5 times larger
// (measured 0.44 rad/s RMS against 0.084).
TEST_F(RealFlight, FlowConventionOfTheReaderFitsTheFlight) {
  FlightLog as_logged = log();
  for (FlowSample& f : as_logged.flow) f.flow_rad = 2.0 * f.gyro_rad.head<2>() - f.flow_rad;
  const double ours = replay_ins(log()).find("flow")->innovation_rms();
  const double logged = replay_ins(as_logged).find("flow")->innovation_rms();
  std::printf("flow innovation RMS: %.3f rad/s in the reader's convention, %.3f as logged\n", ours, logged);
  EXPECT_LT(ours, logged / 3.0);
}

// A vehicle at rest, level, heading north, at the origin for `seconds`: the IMU at 250 Hz, the
// barometer and the magnetometer at 50 Hz, GNSS at 5 Hz, noise-free.
FlightLog at_rest(double seconds) {
  FlightLog log;
  log.source = "test: at rest";
  const double dt = 0.004, g = 9.80665;
  const Vec<3> zero = Vec<3>::Zero(), f_b(0.0, 0.0, -g), field_b(0.2, 0.0, 0.4);
  for (int k = 0; k * dt <= seconds; ++k) {
    const double t = k * dt;
    log.imu.push_back({.t_s = t,
                       .dt_s = dt,
                       .gyro_radps = zero,
                       .accel_mps2 = f_b,
                       .delta_angle_rad = zero,
                       .delta_velocity_mps = f_b * dt});
    if (k % 5 == 0) {
      log.baro.push_back({t, t, 0.0});
      log.mag.push_back({t, t, field_b});
    }
    if (k % 50 == 0) log.gnss.push_back({t, t, zero, zero, 2.0, 3.0, 0.3});
  }
  return log;
}

// The same estimate at the same IMU samples.
void expect_same_track(const InsReplayResult& a, const InsReplayResult& b) {
  ASSERT_EQ(a.track.size(), b.track.size());
  for (std::size_t k = 0; k < a.track.size(); ++k) {
    ASSERT_EQ(a.track[k].t_s, b.track[k].t_s) << k;
    ASSERT_EQ(a.track[k].p_n, b.track[k].p_n) << k;
    ASSERT_EQ(a.track[k].v_n, b.track[k].v_n) << k;
    ASSERT_EQ(a.track[k].q_nb.coeffs(), b.track[k].q_nb.coeffs()) << k;
  }
}

template <class Sample>
void remove_at(std::vector<Sample>& stream, std::size_t k) {
  stream.erase(stream.begin() + static_cast<std::ptrdiff_t>(k));
}

// The replay's error message, "" when it does not throw std::invalid_argument.
std::string replay_error(const FlightLog& log, const InsReplayOptions& o = {}) {
  try {
    replay_ins(log, o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// A track point is t, p, v, q (96 bytes with the quaternion's alignment, against 760 with a
// 9×9 covariance and the wind in it); the covariances (648 bytes each) and the 24-state INS's
// wind are kept beside it, one per point, only when asked for.
TEST(ReplayTrack, PointsAreSmallAndCovariancesKeptOnlyWhenAsked) {
  std::printf("sizeof(InsTrackPoint) = %zu bytes\n", sizeof(InsTrackPoint));
  EXPECT_LE(sizeof(InsTrackPoint), 100u);
  const FlightLog log = at_rest(10.0);
  InsReplayOptions o;
  o.smooth = true;
  const InsReplayResult plain = replay_ins(log, o);
  EXPECT_EQ(plain.track.size(), log.imu.size() - 1);
  EXPECT_TRUE(plain.track_cov_pva.empty());
  EXPECT_TRUE(plain.track_wind_ne.empty());
  EXPECT_TRUE(plain.smoothed_cov_pva.empty());
  EXPECT_GT(plain.smoothed_track.size(), 0u);
  o.track_covariance = true;
  o.mag_wind_states = true;
  const InsReplayResult kept = replay_ins(log, o);
  EXPECT_EQ(kept.track_cov_pva.size(), kept.track.size());
  EXPECT_EQ(kept.track_wind_ne.size(), kept.track.size());
  EXPECT_EQ(kept.smoothed_cov_pva.size(), kept.smoothed_track.size());
  EXPECT_EQ(kept.smoothed_wind_ne.size(), kept.smoothed_track.size());
  EXPECT_TRUE(kept.track_cov_pva.back().allFinite());
  EXPECT_GT(kept.track_cov_pva.back()(0, 0), 0.0);
}

// GIVEN IMU samples whose interval is garbage — a 2³² µs dt (a wrapped or garbage counter), a
//       zero, a negative and a NaN dt, a time stepping back, non-finite readings
// WHEN the log is replayed
// THEN none is integrated: the estimate is the one without them, sample for sample; the
//      intervals are counted as gaps (with the log time they span), the readings as non-finite.
TEST(ReplayImuIntervals, GarbageIntervalsAreGapsNotIntegrated) {
  const FlightLog clean = at_rest(8.0);
  FlightLog bad = clean;
  bad.imu[1000].dt_s = 4294.967296;
  bad.imu[1100].dt_s = 0.0;
  bad.imu[1200].dt_s = -0.004;
  bad.imu[1300].dt_s = NAN;
  bad.imu[1400].t_s = bad.imu[1399].t_s - 1.0;  // back in time
  bad.imu[1500].delta_velocity_mps.x() = NAN;
  bad.imu[1501].t_s = INFINITY;
  FlightLog without = clean;
  for (const std::size_t k : {1501, 1500, 1401, 1400, 1300, 1200, 1100, 1000}) remove_at(without.imu, k);
  const InsReplayResult r = replay_ins(bad), reference = replay_ins(without);
  expect_same_track(r, reference);
  // The step back (1400) and the step from it to the next sample (1401, 1.008 s) are both
  // gaps: the steps are taken from the sample before, integrated or not, so that a clock
  // that jumps and goes on from there costs one sample, not the rest of the log.
  EXPECT_EQ(r.imu_gaps.count, 6);
  EXPECT_NEAR(r.imu_gaps.seconds, 4 * 0.004 + 1.008, 1e-9);  // 1400 itself spans none
  EXPECT_NEAR(r.imu_gaps.longest_s, 4294.967296, 1e-9);
  EXPECT_NEAR(r.imu_gaps.first_s, clean.imu[1000].t_s, 1e-12);
  EXPECT_EQ(r.non_finite.imu, 2);
  EXPECT_EQ(r.non_finite.total(), 2);
  EXPECT_LT(r.track.back().v_n.norm(), 0.1);
  EXPECT_EQ(reference.imu_gaps.count, 0);
}

// GIVEN 3 s of the IMU log lost (a logger dropout, longer than max_imu_interval_s)
// THEN the sample after it is not integrated over the missing time: one gap of 3 s, counted;
//      a shorter dropout (0.5 s) is integrated as before, no gap.
TEST(ReplayImuIntervals, DropoutLongerThanTheLimitIsAGap) {
  FlightLog log = at_rest(10.0);
  log.imu.erase(log.imu.begin() + 1000, log.imu.begin() + 1750);  // 750 samples: 3 s
  const InsReplayResult r = replay_ins(log);
  EXPECT_EQ(r.imu_gaps.count, 1);
  EXPECT_NEAR(r.imu_gaps.seconds, 3.004, 1e-9);
  EXPECT_EQ(r.track.size(), log.imu.size() - 2);
  FlightLog short_dropout = at_rest(10.0);
  short_dropout.imu.erase(short_dropout.imu.begin() + 1000, short_dropout.imu.begin() + 1125);
  EXPECT_EQ(replay_ins(short_dropout).imu_gaps.count, 0);
}

// GIVEN non-finite samples in every aiding stream — the first barometer and magnetometer
//       readings NaN (the filter's start reads them), a GNSS fix with a NaN velocity, a
//       barometer reading with a NaN time in the middle of the log
// WHEN the log is replayed
// THEN it starts on the first finite readings and the estimate is the one without those
//      samples, sample for sample; each stream counts its own; the NaN time did not stop the
//      barometer's stream (every other reading fused).
TEST(ReplayNonFinite, AidingSamplesSkippedAndCountedPerStream) {
  const FlightLog clean = at_rest(6.0);
  FlightLog bad = clean;
  bad.baro[0].altitude_m = NAN;
  bad.mag[0].field_b_gauss.y() = NAN;
  bad.gnss[3].v_n.x() = NAN;
  bad.baro[100].t_s = NAN;
  FlightLog without = clean;
  remove_at(without.baro, 100);
  remove_at(without.baro, 0);
  remove_at(without.mag, 0);
  remove_at(without.gnss, 3);
  const InsReplayResult r = replay_ins(bad), reference = replay_ins(without);
  expect_same_track(r, reference);
  EXPECT_EQ(r.non_finite.baro, 2);
  EXPECT_EQ(r.non_finite.mag, 1);
  EXPECT_EQ(r.non_finite.gnss, 1);
  EXPECT_EQ(r.non_finite.imu, 0);
  EXPECT_EQ(r.find("baro")->samples, static_cast<int>(clean.baro.size()) - 2);
  EXPECT_EQ(r.find("gnss position")->samples, reference.find("gnss position")->samples);
}

// The filter's start: a non-finite first IMU sample is skipped (counted), the next levels it;
// the errors say what was wrong — no IMU sample at all to start on (and why), no specific
// force, a magnetometer reading that gives no heading.
TEST(ReplayStart, SkipsNonFiniteSamplesAndSaysWhatWasWrong) {
  FlightLog log = at_rest(3.0);
  log.imu[0].delta_angle_rad.x() = NAN;
  const InsReplayResult r = replay_ins(log);
  EXPECT_EQ(r.non_finite.imu, 1);
  EXPECT_EQ(r.track.size(), log.imu.size() - 2);
  EXPECT_EQ(r.track.front().t_s, log.imu[2].t_s);

  FlightLog none = at_rest(1.0);
  for (ImuSample& s : none.imu) s.delta_velocity_mps.z() = NAN;
  none.imu[3].delta_velocity_mps.z() = -0.04;
  none.imu[3].dt_s = 0.0;
  const std::string e = replay_error(none);
  std::printf("%s\n", e.c_str());
  EXPECT_NE(e.find("no IMU sample to start the filter on"), std::string::npos) << e;
  EXPECT_NE(e.find(std::to_string(none.imu.size() - 1) + " have non-finite values and 1 an interval"),
            std::string::npos)
      << e;

  FlightLog weightless = at_rest(1.0);
  weightless.imu[0].delta_velocity_mps.setZero();
  const std::string w = replay_error(weightless);
  EXPECT_NE(w.find("reads no specific force"), std::string::npos) << w;

  FlightLog vertical_field = at_rest(1.0);
  for (MagSample& m : vertical_field.mag) m.field_b_gauss = Vec<3>(0.0, 0.0, 0.5);
  const std::string m = replay_error(vertical_field);
  std::printf("%s\n", m.c_str());
  EXPECT_NE(m.find("magnetometer reading"), std::string::npos) << m;
  InsReplayOptions no_mag;
  no_mag.use_mag = false;
  EXPECT_EQ(replay_error(vertical_field, no_mag), "");
}

// The fix that places the position is not fused: first_gnss_fix_s is the first fused after it
// (the next fix, 0.2 s later); with every later fix gated out (far from the first), none.
TEST(ReplayGnss, FirstFixIsTheFirstFused) {
  const FlightLog log = at_rest(3.0);
  const InsReplayResult r = replay_ins(log);
  EXPECT_EQ(r.gnss_position_reset_s, log.gnss[0].t_s);
  EXPECT_EQ(r.first_gnss_fix_s, log.gnss[1].t_s);
  FlightLog jump = at_rest(1.0);  // 5 fixes after the first, fewer than the gate's lock-out
  for (std::size_t k = 1; k < jump.gnss.size(); ++k) jump.gnss[k].p_n.head<2>().setConstant(500.0);
  InsReplayOptions reported;  // the accuracy scale learned from 500 m innovations would open the gate
  reported.aids.get<GnssAid>().params.accuracy_adaptive = false;
  const InsReplayResult j = replay_ins(jump, reported);
  EXPECT_EQ(j.gnss_position_reset_s, jump.gnss[0].t_s);
  EXPECT_EQ(j.find("gnss position")->accepted, 0);
  EXPECT_EQ(j.first_gnss_fix_s, -1.0);
}

}  // namespace test_ins_replay
}  // namespace uavkf::nav
