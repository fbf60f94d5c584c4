// The online guard of one aiding channel (fdi/aid_exclusion.hpp) on synthetic normalised
// innovations at 10 Hz: its alarm, its recovery window, and what it refuses.
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "uavkf/fdi/aid_exclusion.hpp"

namespace uavkf::fdi {
namespace test_aid_exclusion {

constexpr double kRateHz = 10.0;

// GIVEN a 2-row channel, N(0, 1) innovations, then +2σ on row 1 from 60 s to 80 s
// WHEN the CUSUM guard (1 false alarm per hour) takes them
// THEN it declares the channel faulty within 3 s of the onset (measured 0.6 s: a 2σ shift is
//   four times the CUSUM's reference δ/2),
// AND not before it (50 s armed at 1/h: 0.014 false alarms expected),
// AND re-admits it at the first 5 s window after 80 s whose mean is within 1σ, by 90 s (the
//   windows run from the alarm: 75.6-80.6 s still holds the fault, 80.6-85.6 s does not:
//   85.7 s).
TEST(AidChannelGuard, StepDetectedThenReadmittedAfterIt) {
  AidChannelGuard guard(2, kRateHz, AidExclusionOptions{});
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n;
  double faulty_s = NAN, readmitted_s = NAN;
  for (int k = 0; k < 1000; ++k) {
    const double t = k / kRateHz;
    std::array<double, 2> x{n(rng), n(rng)};
    if (t >= 60.0 && t < 80.0) x[1] += 2.0;
    const GuardEvent e = guard.add(t, x);
    if (e == GuardEvent::Faulty && std::isnan(faulty_s)) faulty_s = t;
    if (e == GuardEvent::Readmitted && std::isnan(readmitted_s)) readmitted_s = t;
  }
  std::printf("faulty at %.1f s, re-admitted at %.1f s\n", faulty_s, readmitted_s);
  EXPECT_GE(faulty_s, 60.0);
  EXPECT_LT(faulty_s, 63.0);
  EXPECT_GE(readmitted_s, 80.0);
  EXPECT_LE(readmitted_s, 90.0);
  EXPECT_FALSE(guard.faulty());
}

// GIVEN a channel whose innovations drift away (0.2σ/s from 20 s, for ever)
// WHEN the guard takes them
// THEN it is declared faulty once and never re-admitted.
TEST(AidChannelGuard, KeepsADriftOut) {
  AidChannelGuard guard(1, kRateHz, AidExclusionOptions{});
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n;
  int faulty = 0, readmitted = 0;
  for (int k = 0; k < 1200; ++k) {
    const double t = k / kRateHz;
    const std::array<double, 1> x{n(rng) + (t > 20.0 ? 0.2 * (t - 20.0) : 0.0)};
    const GuardEvent e = guard.add(t, x);
    faulty += e == GuardEvent::Faulty;
    readmitted += e == GuardEvent::Readmitted;
  }
  EXPECT_EQ(faulty, 1);
  EXPECT_EQ(readmitted, 0);
  EXPECT_TRUE(guard.faulty());
}

// GIVEN a guard that is not armed yet (10 s from its first update)
// WHEN a 10σ innovation comes at 5 s
// THEN nothing is declared; a row not processed (NaN) or the wrong size is not tested.
TEST(AidChannelGuard, ArmingAndInputs) {
  AidChannelGuard guard(1, kRateHz, AidExclusionOptions{});
  EXPECT_EQ(guard.add(0.0, std::array<double, 1>{0.0}), GuardEvent::None);
  EXPECT_EQ(guard.add(5.0, std::array<double, 1>{10.0}), GuardEvent::None);
  EXPECT_EQ(guard.add(11.0, std::array<double, 2>{30.0, 30.0}), GuardEvent::None);
  EXPECT_EQ(guard.add(11.0, std::array<double, 1>{NAN}), GuardEvent::None);
  EXPECT_EQ(guard.alarms(), 0);
  EXPECT_EQ(guard.add(11.1, std::array<double, 1>{30.0}), GuardEvent::Faulty);
}

TEST(AidChannelGuard, RefusesWhatItCannotSet) {
  EXPECT_THROW(AidChannelGuard(1, kRateHz, AidExclusionOptions{.test = ResidualTest::Glr}),
               std::invalid_argument);
  EXPECT_THROW(AidChannelGuard(4, kRateHz, AidExclusionOptions{}), std::invalid_argument);
  EXPECT_THROW(AidChannelGuard(1, NAN, AidExclusionOptions{}), std::invalid_argument);
  EXPECT_THROW(AidChannelGuard(1, kRateHz, AidExclusionOptions{.recovery_s = 0.0}), std::invalid_argument);
  EXPECT_NO_THROW(AidChannelGuard(3, kRateHz, AidExclusionOptions{.test = ResidualTest::Sprt}));
  EXPECT_NO_THROW(AidChannelGuard(3, kRateHz, AidExclusionOptions{.test = ResidualTest::ChiSquare}));
}

}  // namespace test_aid_exclusion
}  // namespace uavkf::fdi
