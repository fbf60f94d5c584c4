// The residual monitor: each source's tests at their stated rates (the per-axis tests sharing
// the source's budget), a bias found on its axis with its sign, and bad input refused.
#include <random>

#include <gtest/gtest.h>

#include "uavkf/fdi/residual_monitor.hpp"
#include "uavkf/fdi/whiten.hpp"

namespace uavkf::fdi {
namespace test_residual_monitor {

int count(const ResidualMonitor& m, ResidualTest test) {
  return static_cast<int>(std::count_if(m.detections().begin(), m.detections().end(),
                                        [&](const Detection& d) { return d.test == test; }));
}

TEST(ResidualMonitor, GivenFaultFreeInnovationsThenEachTestKeepsItsSourcesBudget) {
  // 36 false alarms per hour at 10 Hz: 1e-3 per sample; 200,000 samples: 200 expected per test.
  ResidualTestOptions o;
  o.false_alarms_per_hour = 36.0;
  ResidualMonitor m(o);
  const std::size_t gnss = m.add_source("gnss position", 2, 10.0);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n;
  for (int k = 0; k < 200000; ++k) {
    const double x[2] = {n(rng), n(rng)};
    ASSERT_EQ(m.add(gnss, 0.1 * k, x), Status::Accepted);
  }
  // Poisson: 200 ± 14 (1σ); the factors are the detectors' own, measured in test_detectors.cpp.
  EXPECT_NEAR(count(m, ResidualTest::ChiSquare), 200, 45);
  EXPECT_NEAR(count(m, ResidualTest::WindowedChiSquare), 200, 45);
  EXPECT_NEAR(count(m, ResidualTest::Cusum), 200, 45);  // both axes together
  EXPECT_NEAR(count(m, ResidualTest::Sprt), 200, 45);
  EXPECT_LT(count(m, ResidualTest::Glr), 200 * 0.3 + 30);
}

TEST(ResidualMonitor, GivenA3SigmaBiasStepOnOneAxisThenItIsFoundThereWithinTwoSeconds) {
  // GNSS at 5 Hz, one false alarm per flight hour per test; the east row steps by −3σ at 60 s.
  ResidualMonitor m;
  const std::size_t gnss = m.add_source("gnss position", 2, 5.0);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n;
  for (int k = 0; k < 400; ++k) {
    const double t = 0.2 * k;
    const double x[2] = {n(rng), n(rng) - (t >= 60.0 ? 3.0 : 0.0)};
    m.add(gnss, t, x);
  }
  const auto first = std::find_if(m.detections().begin(), m.detections().end(),
                                  [](const Detection& d) { return d.t_s >= 60.0; });
  ASSERT_NE(first, m.detections().end());
  EXPECT_LE(first->t_s - 60.0, 2.0);
  for (const Detection& d : m.detections()) {
    if (d.t_s < 60.0 || d.axis < 0) continue;
    EXPECT_EQ(d.axis, 1);
    EXPECT_EQ(d.direction, -1);
  }
  EXPECT_EQ(m.source_name(first->source), "gnss position");
}

TEST(ResidualMonitor, GivenRowsNotFusedOrBadInputThenOnlyWhatCanBeTestedIsTested) {
  ResidualMonitor m;
  const std::size_t s = m.add_source("gnss velocity", 2, 5.0);
  const double one_row[2] = {0.5, NAN};
  EXPECT_EQ(m.add(s, 0.0, one_row), Status::Accepted);  // the per-axis tests on row 0
  const double none[2] = {NAN, NAN};
  EXPECT_EQ(m.add(s, 0.2, none), Status::InvalidInput);
  const double three[3] = {0.1, 0.2, 0.3};
  EXPECT_EQ(m.add(s, 0.4, three), Status::InvalidInput);  // the wrong number of rows
  EXPECT_EQ(m.add(7, 0.4, std::span<const double>(three, 2)), Status::InvalidInput);
  EXPECT_EQ(m.add(s, NAN, std::span<const double>(three, 2)), Status::InvalidInput);
  EXPECT_THROW(m.add_source("bad", 4, 5.0), std::invalid_argument);
  EXPECT_THROW(m.add_source("bad", 1, 0.0), std::invalid_argument);
  ResidualTestOptions o;
  o.tests.clear();
  EXPECT_THROW(ResidualMonitor{o}, std::invalid_argument);
}

TEST(ResidualMonitor, GivenAVectorUpdateThenWhiteningKeepsTheNis) {
  UpdateReport<2> r;
  r.innovation = Vec<2>(1.0, -2.0);
  r.S << 4.0, 1.5, 1.5, 2.0;
  Vec<2> w;
  ASSERT_TRUE(whiten(r, w));
  EXPECT_NEAR(w.squaredNorm(), r.innovation.dot(r.S.ldlt().solve(r.innovation)), 1e-12);
  EXPECT_NEAR(w.x(), 0.5, 1e-15);  // L = [[2, 0], [0.75, √(2 − 0.5625)]]: the first row is ν₀/2
  r.S(1, 1) = -1.0;
  const Vec<2> before = w;
  EXPECT_FALSE(whiten(r, w));
  EXPECT_EQ(w, before);
}

TEST(DetectionEpisodes, GivenInterleavedAlarmsThenEachTestAndAxisHasItsOwnRuns) {
  using T = ResidualTest;
  const std::vector<Detection> d = {
      {0.0, 0, T::Cusum, 0, 5.0, 4.0, 1},        {0.2, 0, T::Cusum, 1, 8.0, 4.0, 1},  // another axis
      {0.5, 0, T::Cusum, 0, 6.0, 4.0, 1},                                             // continues axis 0
      {0.6, 1, T::Cusum, 0, 4.4, 4.0, 1},                                             // another source
      {1.5, 0, T::Cusum, 0, 4.2, 4.0, 1},                                             // exactly the gap: new
      {3.0, 0, T::ChiSquare, -1, 20.0, 10.0, 0}, {3.9, 0, T::ChiSquare, -1, 30.0, 10.0, 0}};
  const std::vector<DetectionEpisode> e = episodes(d, 1.0);
  ASSERT_EQ(e.size(), 5u);
  EXPECT_EQ(e[0].axis, 0);
  EXPECT_EQ(e[0].alarms, 2);
  EXPECT_DOUBLE_EQ(e[0].end_s, 0.5);
  EXPECT_DOUBLE_EQ(e[0].peak_ratio, 1.5);
  EXPECT_EQ(e[1].axis, 1);
  EXPECT_EQ(e[2].source, 1u);
  EXPECT_DOUBLE_EQ(e[3].start_s, 1.5);  // 1.0 s after the last: not "less than" the gap
  EXPECT_EQ(e[3].alarms, 1);
  EXPECT_EQ(e[4].test, T::ChiSquare);
  EXPECT_EQ(e[4].alarms, 2);
  EXPECT_DOUBLE_EQ(e[4].peak_ratio, 3.0);
  EXPECT_TRUE(episodes({}, 1.0).empty());
}

TEST(ResidualMonitor, GivenARateNoTestCanHaveThenTheSourceIsNamed) {
  ResidualTestOptions o;
  o.false_alarms_per_hour = 1000.0;  // 0.28 per sample at 1 Hz: a block of 10 would need 2.8
  ResidualMonitor m(o);
  EXPECT_THROW(
      {
        try {
          m.add_source("gnss position", 2, 1.0);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("'gnss position' at 1"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
}

TEST(ResidualMonitor, TestNamesRoundTrip) {
  for (const ResidualTest t : residual_tests()) EXPECT_EQ(residual_test(to_string(t)), t);
  EXPECT_EQ(residual_tests().size(), 5u);
  EXPECT_THROW(residual_test("kalman"), std::invalid_argument);
}

}  // namespace test_residual_monitor
}  // namespace uavkf::fdi
