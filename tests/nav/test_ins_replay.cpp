// The INS over the real flight of ../shared/data/px4_replay_optical_flow (327 s, GNSS from
// 203 s, range finder and optical flow): the figures the issue compares with PX4-ECL run over
// the same flight with default settings — GNSS horizontal position innovation RMS 2.61 m,
// velocity 0.70 m/s, normalised innovation RMS ≈ 0.25, and after a 20 s GNSS outage from
// 267 s an error of 27.7 m when the fixes return (10.5 m with optical flow). Skips without
// the data.
#include <cmath>
#include <cstdio>
#include <filesystem>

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
  const Vec<2> wind = r.track.back().wind_ne;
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
  EXPECT_TRUE(heading.track.back().wind_ne.hasNaN());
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

}  // namespace test_ins_replay
}  // namespace uavkf::nav
