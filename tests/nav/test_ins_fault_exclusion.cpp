// Online fault handling in the INS replay (InsReplayOptions::fault_exclusion, fdi/
// aid_exclusion.hpp): a CUSUM per aiding channel (1 false alarm per hour per channel) excludes
// the faulty channel and re-admits it once its innovations agree with the INS again; the [34]
// response fuses it with its R scaled instead. Short simulated flights (the campaign's circle,
// the fault from 20 s: the guards arm 10 s after each channel's first update; IMU at 100 Hz
// and physics at 500 Hz to keep the tests short under ASan), each replayed with and without
// fault handling (the fault-unaware INS) on the same log. Every figure quoted was measured on
// these seeds; the bounds are the campaign's mean delays with room for one flight's spread.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/eval/rmse.hpp"
#include "uavkf/nav/ins_replay.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {
namespace test_ins_fault_exclusion {

constexpr double kFaultStartS = 20.0;

// The faults campaign's circle (suites/faults.toml): 5 m radius, 20 s period, 5 m up.
sim::SimulationConfig circle(std::uint64_t seed, double duration_s, std::vector<sim::SensorFault> faults) {
  sim::SimulationConfig c;
  c.trajectory = sim::Circle{Vec<3>{0.0, 0.0, -5.0}, 5.0, 20.0};
  c.initial.p_n = Vec<3>{5.0, 0.0, -5.0};
  c.duration_s = duration_s;
  c.physics_rate_hz = 500.0;
  c.imu.rate_hz = 100.0;
  c.seed = seed;
  c.sensor_faults = std::move(faults);
  return c;
}

sim::SensorFault fault(sim::SensorChannel channel, sim::SensorFaultKind kind, double end_s,
                       Vec<3> magnitude) {
  return {.channel = channel, .kind = kind, .start_s = kFaultStartS, .end_s = end_s, .magnitude = magnitude};
}

struct Replays {
  FlightLog log;
  InsReplayResult unaware, handled;
};

void print(const InsReplayResult& r) {
  for (const FaultInterval& f : r.fault_intervals)
    std::printf("  %s faulty %.2f-%.2f s (%d alarms)\n", f.channel.c_str(), f.start_s, f.end_s, f.alarms);
}

InsReplayResult handled(const FlightLog& log, const sim::SimulationConfig& c, fdi::FaultResponse response) {
  InsReplayOptions o;
  o.ins.declination_rad = c.mag.declination_rad;
  o.fault_exclusion = fdi::AidExclusionOptions{.response = response};
  InsReplayResult r = replay_ins(log, o);
  print(r);
  return r;
}

Replays replay(const sim::SimulationConfig& c) {
  Replays out{sim::simulate(c), {}, {}};
  InsReplayOptions o;
  o.ins.declination_rad = c.mag.declination_rad;
  out.unaware = replay_ins(out.log, o);
  out.handled = handled(out.log, c, fdi::FaultResponse::Exclude);
  return out;
}

// RMSE of the position axes [first, first + n) over truth samples in [from_s, to_s); heights
// from where the replay began (the barometer's first reading is its bias).
double position_rmse(const FlightLog& log, const InsReplayResult& r, double from_s, double to_s, int first,
                     int n) {
  eval::Rmse e;
  const double datum = log.truth.front().p_n.z();
  for (const TruthSample& t : log.truth) {
    if (t.t_s < from_s || t.t_s >= to_s) continue;
    const auto p = std::lower_bound(r.track.begin(), r.track.end(), t.t_s,
                                    [](const InsTrackPoint& a, double s) { return a.t_s < s; });
    if (p == r.track.end()) continue;
    Vec<3> truth = t.p_n;
    truth.z() -= datum;
    e.add(Vec<3>(truth - p->p_n).segment(first, n));
  }
  return e.value();
}

std::vector<FaultInterval> on(const InsReplayResult& r, const std::string& channel) {
  std::vector<FaultInterval> out;
  std::copy_if(r.fault_intervals.begin(), r.fault_intervals.end(), std::back_inserter(out),
               [&](const FaultInterval& f) { return f.channel == channel; });
  return out;
}

struct Errors {
  double unaware, handled;
};

Errors during(const Replays& r, const InsReplayResult& handled, double end_s, int first, int n) {
  const Errors e{position_rmse(r.log, r.unaware, kFaultStartS, end_s, first, n),
                 position_rmse(r.log, handled, kFaultStartS, end_s, first, n)};
  std::printf("  position RMSE during the fault: fault-unaware %.3f m, handled %.3f m\n", e.unaware,
              e.handled);
  return e;
}

// No channel declared faulty before the fault (10 s armed in each flight).
void expect_none_before_the_fault(const InsReplayResult& r) {
  for (const FaultInterval& f : r.fault_intervals) EXPECT_GE(f.start_s, kFaultStartS) << f.channel;
}

// GIVEN a fault-free 30 s flight (GNSS, baro, mag, range, flow)
// WHEN the INS replays it with the CUSUM exclusion
// THEN no channel is declared faulty (6 channels × 20 s armed at 1 per hour: 0.03 false
// alarms expected): nothing is overridden, and the replay is the fault-unaware one.
TEST(InsFaultExclusion, FaultFreeFlightExcludesNothing) {
  const sim::SimulationConfig c = circle(11, 30.0, {});
  const InsReplayResult r = handled(sim::simulate(c), c, fdi::FaultResponse::Exclude);
  EXPECT_TRUE(r.fault_intervals.empty());
}

// GIVEN a 1.5 m north GNSS position bias (3σ of the receiver) from 20 s to 28 s
// WHEN the INS replays with the exclusion
// THEN GNSS position alone is excluded (its velocity goes on), within 3 s of the onset (the
//   campaign's CUSUM mean delay: 0.91 s; measured 0.60 s),
// AND it is re-admitted after the fault ends, within 10 s (two 5 s recovery windows; 2.6 s),
// AND the horizontal position error during the fault is below the fault-unaware INS's (0.41 m against 1.00
// m). WHEN the INS replays with the [34] response instead THEN GNSS position is declared faulty within 3 s
// and healthy again after the fault, and the
//   error during the fault is between the two (0.60 m; faulty 20.6-30.6 s): the scaled fixes still pull.
TEST(InsFaultExclusion, GnssBiasStepExcludedAndReadmitted) {
  const double end_s = 28.0;
  const Replays r = replay(circle(
      12, 36.0, {fault(sim::SensorChannel::Gnss, sim::SensorFaultKind::BiasStep, end_s, {1.5, 0, 0})}));
  const auto gnss = on(r.handled, "gnss position");
  ASSERT_EQ(gnss.size(), 1u);
  EXPECT_EQ(r.handled.fault_intervals.size(), 1u);
  EXPECT_GE(gnss[0].start_s, kFaultStartS);
  EXPECT_LT(gnss[0].start_s, kFaultStartS + 3.0);
  EXPECT_GE(gnss[0].end_s, end_s);
  EXPECT_LT(gnss[0].end_s, end_s + 10.0);
  const Errors e = during(r, r.handled, end_s, 0, 2);
  EXPECT_LT(e.handled, e.unaware);

  const InsReplayResult scaled = handled(r.log, circle(12, 36.0, {}), fdi::FaultResponse::ScaleNoise);
  const auto scaled_gnss = on(scaled, "gnss position");
  ASSERT_GE(scaled_gnss.size(), 1u);
  EXPECT_GE(scaled_gnss[0].start_s, kFaultStartS);
  EXPECT_LT(scaled_gnss[0].start_s, kFaultStartS + 3.0);
  EXPECT_GE(scaled_gnss.back().end_s, end_s);
  const Errors s = during(r, scaled, end_s, 0, 2);
  EXPECT_LT(s.handled, e.unaware);
  EXPECT_GT(s.handled, e.handled);
}

// GIVEN a GNSS position drift of (0.1, 0.05) m/s from 20 s to 40 s (2.2 m at its end)
// WHEN the INS replays with the exclusion
// THEN GNSS position is excluded within 15 s (the campaign's mean delay for 0.11 m/s: 9.75 s; 8.4 s)
// AND it stays out while the drift goes on: one interval, closed only after 40 s
// AND re-admitted within 10 s of the drift's end (3.6 s),
// AND the horizontal error during the drift is below the fault-unaware INS's (0.37 m against 0.87 m).
TEST(InsFaultExclusion, GnssDriftStaysOutUntilItEnds) {
  const double end_s = 40.0;
  const Replays r = replay(circle(
      13, 46.0, {fault(sim::SensorChannel::Gnss, sim::SensorFaultKind::Drift, end_s, {0.1, 0.05, 0})}));
  expect_none_before_the_fault(r.handled);
  const auto gnss = on(r.handled, "gnss position");
  ASSERT_EQ(gnss.size(), 1u);
  EXPECT_LT(gnss[0].start_s, kFaultStartS + 15.0);
  EXPECT_GE(gnss[0].end_s, end_s);
  EXPECT_LT(gnss[0].end_s, end_s + 10.0);
  const Errors e = during(r, r.handled, end_s, 0, 2);
  EXPECT_LT(e.handled, e.unaware);
}

// GIVEN a 1.5 m barometer bias step from 20 s to 28 s, no range finder (the baro the only
//   height reference but the GNSS vertical velocity)
// WHEN the INS replays with the exclusion
// THEN the baro is excluded within 2 s (campaign: 0.25 s; 0.18 s), re-admitted within 10 s of the
//   end (2.2 s),
// AND the height error during the fault is below the fault-unaware INS's (0.19 m against 0.94 m).
TEST(InsFaultExclusion, BaroStepExcludedAndReadmitted) {
  const double end_s = 28.0;
  sim::SimulationConfig c =
      circle(14, 36.0, {fault(sim::SensorChannel::Baro, sim::SensorFaultKind::BiasStep, end_s, {1.5, 0, 0})});
  c.range.enabled = c.flow.enabled = false;
  const Replays r = replay(c);
  expect_none_before_the_fault(r.handled);
  const auto baro = on(r.handled, "baro");
  ASSERT_GE(baro.size(), 1u);
  EXPECT_LT(baro[0].start_s, kFaultStartS + 2.0);
  EXPECT_GE(baro.back().end_s, end_s);
  EXPECT_LT(baro.back().end_s, end_s + 10.0);
  const Errors e = during(r, r.handled, end_s, 2, 1);
  EXPECT_LT(e.handled, e.unaware);
}

// GIVEN a 0.5 m range-finder bias step (17σ of its 0.03 m) from 20 s to 28 s
// WHEN the INS replays with the exclusion
// THEN the range finder is excluded within 2 s (0.55 s) and re-admitted within 10 s of the end (2.6 s),
// AND the height error during the fault is below the fault-unaware INS's (0.13 m against 0.20 m).
TEST(InsFaultExclusion, RangeFinderStepExcludedAndReadmitted) {
  const double end_s = 28.0;
  const Replays r = replay(circle(
      15, 36.0, {fault(sim::SensorChannel::Range, sim::SensorFaultKind::BiasStep, end_s, {0.5, 0, 0})}));
  expect_none_before_the_fault(r.handled);
  const auto range = on(r.handled, "range");
  ASSERT_GE(range.size(), 1u);
  EXPECT_LT(range[0].start_s, kFaultStartS + 2.0);
  EXPECT_GE(range.back().end_s, end_s);
  EXPECT_LT(range.back().end_s, end_s + 10.0);
  const Errors e = during(r, r.handled, end_s, 2, 1);
  EXPECT_LT(e.handled, e.unaware);
}

}  // namespace test_ins_fault_exclusion
}  // namespace uavkf::nav
