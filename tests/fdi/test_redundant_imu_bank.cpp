// The redundant-IMU bank (fdi/redundant_imu_bank.hpp) on simulated flights with three units:
// fault-free, one gyro bias step on unit 1, and a second on unit 2; against plain averaging
// and voting (the per-axis median) of the same units. One seed, two 18 s flights at a 500 Hz
// physics rate (the test's time: 2 flights, 2 banks and 4 single filters under ASan).
#include <cmath>
#include <map>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/fdi/redundant_imu_bank.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::fdi {
namespace test_redundant_imu_bank {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr double kFirstFaultS = 7.0, kSecondFaultS = 12.0;
constexpr double kSettledS = 4.0;  // the filters' heading has converged (errors counted after)

// Gyro bias steps of 2-3 deg/s, both of one sign per axis (so that the median of three units
// is a faulty reading once two are faulty).
sim::SensorFault gyro_step(int unit, double start_s, const Vec<3>& magnitude) {
  return {.channel = sim::SensorChannel::Gyro,
          .kind = sim::SensorFaultKind::BiasStep,
          .start_s = start_s,
          .magnitude = magnitude,
          .unit = unit};
}

enum class Faults { None, Double };

const FlightLog& flight(Faults faults) {
  static std::map<Faults, FlightLog> logs;
  if (const auto it = logs.find(faults); it != logs.end()) return it->second;
  sim::SimulationConfig c;
  c.imu_units = 3;
  c.duration_s = 18.0;
  c.physics_rate_hz = 500.0;  // every sensor's rate divides it
  c.trajectory = sim::Circle{.center_n = Vec<3>(0.0, 0.0, -3.0), .radius_m = 3.0, .period_s = 15.0};
  c.initial.p_n = sim::reference_at(c.trajectory, 0.0).p_n;
  c.range.enabled = c.flow.enabled = false;
  if (faults == Faults::Double)
    c.sensor_faults.push_back(gyro_step(1, kFirstFaultS, Vec<3>(0.05, 0.03, 0.02)));
  if (faults == Faults::Double)
    c.sensor_faults.push_back(gyro_step(2, kSecondFaultS, Vec<3>(0.04, 0.05, 0.03)));
  return logs.emplace(faults, sim::simulate(c)).first->second;
}

// The RMS total attitude error (deg) over [from_s, to_s), against the truth sample at or
// just before each epoch (truth at 100 Hz, epochs at 250 Hz).
double rmse_deg(const std::vector<AttitudeAt>& track, const FlightLog& log, double from_s,
                double to_s = 1e300) {
  double sum = 0.0;
  int n = 0;
  std::size_t k = 0;
  for (const AttitudeAt& a : track) {
    while (k < log.truth.size() && log.truth[k].t_s <= a.t_s + 1e-9) ++k;
    if (k == 0 || a.t_s < from_s || a.t_s >= to_s) continue;
    const double e = eval::attitude_error(a.q_nb, log.truth[k - 1].q_nb).total_rad * kDeg;
    sum += e * e;
    ++n;
  }
  return std::sqrt(sum / n);
}

struct BankRun {
  std::vector<AttitudeAt> track;
  std::vector<Isolation> isolations;
};

BankRun run_bank(const FlightLog& log) {
  RedundantImuBank bank(3);
  BankRun r;
  r.track = run_units(log, bank);
  r.isolations = bank.isolations();
  return r;
}

std::vector<AttitudeAt> run_combined(const FlightLog& log, UnitCombination how) {
  CombinedUnitsAhrs ahrs(how);
  return run_units(log, ahrs);
}

TEST(Combine, GivenThreeReadingsThenTheMeanAndTheMedianPerAxis) {
  const std::vector<Vec<3>> v = {{1.0, 5.0, -1.0}, {2.0, 0.0, -3.0}, {9.0, 1.0, -2.0}};
  EXPECT_TRUE(combine(v, UnitCombination::Average).isApprox(Vec<3>(4.0, 2.0, -2.0)));
  EXPECT_TRUE(combine(v, UnitCombination::Median).isApprox(Vec<3>(2.0, 1.0, -2.0)));
  EXPECT_TRUE(combine(std::span(v).first(2), UnitCombination::Median).isApprox(Vec<3>(1.5, 2.5, -2.0)));
}

TEST(RedundantImuBank, GivenThreeUnitsWhenAGyroFaultsAndThenASecondThenEachIsIsolatedAndTheAttitudeSurvives) {
  // GIVEN three units flown fault-free, and the same flight with a gyro bias step on unit 1 at
  // 7 s and another on unit 2 at 12 s (one process: ctest runs each test alone, so the
  // fault-free reference is flown once here rather than in a test of its own)
  const FlightLog& clean = flight(Faults::None);
  const FlightLog& faulty = flight(Faults::Double);
  ASSERT_EQ(faulty.redundant_imu.size(), 2u);
  const BankRun free_bank = run_bank(clean), bank = run_bank(faulty);
  const auto avg = [](const FlightLog& log) { return run_combined(log, UnitCombination::Average); };
  const auto vote = [](const FlightLog& log) { return run_combined(log, UnitCombination::Median); };
  const std::vector<AttitudeAt> free_avg = avg(clean), free_vote = vote(clean), f_avg = avg(faulty),
                                f_vote = vote(faulty);

  // THEN fault-free, no unit is isolated, and the bank (the mean of three filters) is as good
  // as one filter on averaged readings (measured: bank 3.51, average 3.95, vote 4.12 deg; the
  // MEKF's common parameters count the circle's centripetal acceleration as noise)
  EXPECT_TRUE(free_bank.isolations.empty()) << "unit " << free_bank.isolations.front().unit << " at "
                                            << free_bank.isolations.front().detected_s << " s";
  const double free_s = rmse_deg(free_bank.track, clean, kSettledS);
  const double free_single_s = rmse_deg(free_bank.track, clean, kSettledS, kSecondFaultS);
  std::printf("fault-free RMSE: bank %.3f deg, average %.3f, vote %.3f\n", free_s,
              rmse_deg(free_avg, clean, kSettledS), rmse_deg(free_vote, clean, kSettledS));
  EXPECT_LT(free_s, 1.1 * rmse_deg(free_avg, clean, kSettledS));

  // AND the first fault is isolated to unit 1 by the parity test within 0.1 s (its 0.05 rad/s
  // on x is 29 sigma of the parity residual: measured on the fault's first sample), and until
  // the second fault the bank's error stays within 1.5x the fault-free one (measured 1.31x:
  // the mean of two filters instead of three, each with its own accelerometer's tilt; the
  // average, 3.89 deg, and the vote, 3.59, are no worse yet: a third of the fault takes
  // longer than these 5 s to tilt a filter)
  ASSERT_GE(bank.isolations.size(), 1u);
  const Isolation& first = bank.isolations[0];
  EXPECT_EQ(first.unit, 1);
  EXPECT_FALSE(first.analytical);
  EXPECT_GE(first.detected_s, kFirstFaultS);
  EXPECT_LT(first.detected_s - kFirstFaultS, 0.1);
  const double single_s = rmse_deg(bank.track, faulty, kSettledS, kSecondFaultS);
  const double single_avg = rmse_deg(f_avg, faulty, kSettledS, kSecondFaultS);
  const double single_vote = rmse_deg(f_vote, faulty, kSettledS, kSecondFaultS);
  std::printf(
      "single fault: isolated after %.3f s; RMSE to %.0f s: bank %.3f deg (fault-free %.3f), average %.3f, "
      "vote %.3f\n",
      first.detected_s - kFirstFaultS, kSecondFaultS, single_s, free_single_s, single_avg, single_vote);
  EXPECT_LT(single_s, 1.5 * free_single_s);

  // AND the second fault, with two healthy units left, is detected at once and isolated to
  // unit 2 by the units' own consistency after the tie window; over the whole flight the
  // bank's error stays within twice the fault-free one (the target; measured 1.26x:
  // 4.41 against 3.51 deg), while voting, whose median is now a faulty reading, does not
  // (8.17 deg, 2.3x), and averaging keeps two thirds of the faults (6.90 deg, 1.56x the bank's)
  ASSERT_EQ(bank.isolations.size(), 2u);
  const Isolation& second = bank.isolations[1];
  EXPECT_EQ(second.unit, 2);
  EXPECT_TRUE(second.analytical);
  EXPECT_GE(second.detected_s, kSecondFaultS);
  EXPECT_LT(second.detected_s - kSecondFaultS, 0.1);
  const double double_s = rmse_deg(bank.track, faulty, kSettledS);
  const double double_avg = rmse_deg(f_avg, faulty, kSettledS),
               double_vote = rmse_deg(f_vote, faulty, kSettledS);
  std::printf(
      "double fault: detected after %.3f s, isolated at %.3f s; RMSE bank %.3f deg (fault-free %.3f), "
      "average %.3f, vote %.3f\n",
      second.detected_s - kSecondFaultS, second.isolated_s, double_s, free_s, double_avg, double_vote);
  EXPECT_LE(double_s, 2.0 * free_s);
  EXPECT_GT(double_vote, 2.0 * free_s);
  EXPECT_GT(double_avg, 1.4 * double_s);
}

}  // namespace test_redundant_imu_bank
}  // namespace uavkf::fdi
