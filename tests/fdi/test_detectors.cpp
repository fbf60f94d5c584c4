// The residual tests of fdi/: their false-alarm rates measured by simulation against the rate
// their thresholds were set from, and their detection delays against the closed forms.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/fdi/chi_square_detector.hpp"
#include "uavkf/fdi/cusum_detector.hpp"
#include "uavkf/fdi/glr_detector.hpp"
#include "uavkf/fdi/sprt_detector.hpp"
#include "uavkf/fdi/windowed_chi_square_detector.hpp"

namespace uavkf::fdi {
namespace test_detectors {

constexpr double kRate = 1e-3;  // false alarms per sample the thresholds are set for
constexpr int kSamples = 400000;

struct Normal {
  std::mt19937_64 rng;
  std::normal_distribution<double> n{0.0, 1.0};
  explicit Normal(std::uint64_t seed) : rng(seed) {}
  double operator()() { return n(rng); }
  double squared() {
    const double x = n(rng);
    return x * x;
  }
};

// Alarms per sample over kSamples fault-free samples.
template <class Sample>
double false_alarm_rate(Sample&& sample) {
  int alarms = 0;
  for (int k = 0; k < kSamples; ++k) alarms += sample();
  return static_cast<double>(alarms) / kSamples;
}

// 400 expected alarms: the Poisson 1σ of the count is 5%, so ±15% holds an exact threshold.
constexpr double kPoisson3Sigma = 0.15;

TEST(ChiSquareDetector, GivenFaultFreeInnovationsThenItAlarmsAtItsRate) {
  Normal z(1);
  const ChiSquareDetector d(3, kRate);
  const double rate = false_alarm_rate([&] { return d.add(z.squared() + z.squared() + z.squared()).alarm; });
  EXPECT_NEAR(rate / kRate, 1.0, kPoisson3Sigma);
}

TEST(WindowedChiSquareDetector, GivenFaultFreeInnovationsThenItAlarmsAtItsRate) {
  Normal z(2);
  WindowedChiSquareDetector d(2, 10, kRate);
  const double rate = false_alarm_rate([&] { return d.add(z.squared() + z.squared()).alarm; });
  EXPECT_NEAR(rate / kRate, 1.0, kPoisson3Sigma);
}

TEST(CusumDetector, GivenFaultFreeInnovationsThenTheMarkovChainThresholdGivesItsRate) {
  for (const double shift : {1.0, 3.0}) {
    Normal z(3);
    CusumDetector d(shift, kRate);
    const double rate = false_alarm_rate([&] { return d.add(z()).alarm; });
    EXPECT_NEAR(rate / kRate, 1.0, kPoisson3Sigma) << "shift " << shift << " sigma";
  }
}

TEST(SprtDetector, GivenFaultFreeInnovationsThenWaldsThresholdsLessTheOvershootGiveItsRate) {
  Normal z(4);
  SprtDetector d(1.0, kRate);
  const double rate = false_alarm_rate([&] { return d.add(z()).alarm; });
  // With Siegmund's overshoot the boundaries stop where Wald's would: measured 0.96 of the rate
  // over 2e6 samples (0.49 without the correction).
  EXPECT_NEAR(rate / kRate, 0.96, kPoisson3Sigma);
}

TEST(GlrDetector, GivenFaultFreeInnovationsThenTheBonferroniThresholdIsConservative) {
  Normal z(5);
  GlrDetector<3> d(20, kRate);
  const double rate = false_alarm_rate([&] { return d.add(Vec<3>(z(), z(), z())).alarm; });
  // The onsets' statistics are correlated: the real rate is a quarter of the bound's (0.256
  // over 1e6 samples). ±15% of 100 expected alarms is ±1.5σ of the count: ±0.1 holds ±3σ.
  EXPECT_GT(rate / kRate, 0.256 - 0.1);
  EXPECT_LT(rate / kRate, 0.256 + 0.1);
}

// Mean samples from a shift's onset to the alarm, over `runs` onsets.
template <class Detector, class Add>
double mean_delay(Detector& d, Add&& add, double shift, int runs, std::uint64_t seed) {
  Normal z(seed);
  double total = 0.0;
  for (int r = 0; r < runs; ++r) {
    d.reset();
    int n = 1;
    while (!add(d, z() + shift).alarm) ++n;
    total += n;
  }
  return total / runs;
}

TEST(CusumDetector, GivenAShiftItIsTunedForThenTheDelayIsTheChainsRunLength) {
  for (const double shift : {1.0, 2.0}) {
    CusumDetector d(shift, kRate);
    const double measured = mean_delay(
        d, [](CusumDetector& c, double x) { return c.add(x); }, shift, 4000, 6);
    // The side that sees the shift (the other's alarms are ~1e-3 as likely); 4000 runs: the
    // mean's σ is ~1% of it.
    const double predicted = cusum_run_length(d.threshold(), d.reference(), shift);
    EXPECT_NEAR(measured / predicted, 1.0, 0.05) << "shift " << shift;
  }
}

TEST(SprtDetector, GivenAShiftItIsTunedForThenTheDelayIsWaldsMeanSampleNumber) {
  SprtDetector d(1.0, kRate);
  const double measured = mean_delay(
      d, [](SprtDetector& s, double x) { return s.add(x); }, 1.0, 4000, 7);
  // Wald's E₁[N] ≈ ((1 − β)A + β B)/(δ²/2) at the boundaries as crossed, A − ρ + ρ and B + ρ − ρ.
  const double predicted =
      (0.99 * (d.upper_threshold() + d.overshoot()) + 0.01 * (d.lower_threshold() - d.overshoot())) / 0.5;
  EXPECT_NEAR(measured / predicted, 1.0, 0.1);
}

TEST(Detectors, GivenASmallBiasThenTheSequentialTestsFindItFasterThanThePerSampleTest) {
  // A 1σ bias: the per-sample χ² test (threshold 10.8) sees it in ~1 sample of 100, the
  // CUSUM in tens.
  const ChiSquareDetector chi(1, kRate);
  CusumDetector cusum(1.0, kRate);
  WindowedChiSquareDetector window(1, 30, kRate);
  Normal z(8);
  int first_chi = -1, first_cusum = -1, first_window = -1;
  for (int k = 0; k < 5000 && (first_chi < 0 || first_cusum < 0 || first_window < 0); ++k) {
    const double x = z() + 1.0;
    if (first_chi < 0 && chi.add(x * x).alarm) first_chi = k;
    if (first_cusum < 0 && cusum.add(x).alarm) first_cusum = k;
    if (first_window < 0 && window.add(x * x).alarm) first_window = k;
  }
  ASSERT_GE(first_cusum, 0);
  ASSERT_GE(first_window, 0);
  EXPECT_LT(first_cusum, 60);
  EXPECT_LT(first_window, 60);
  EXPECT_GT(first_chi, first_cusum);
}

TEST(GlrDetector, GivenAJumpThenItEstimatesTheOnsetAndTheJump) {
  // Over 400 onsets after 20 fault-free samples each: at the alarm, the most likely onset and
  // the jump's estimate there (the mean of the samples since).
  GlrDetector<2> d(40, kRate);
  Normal z(9);
  const Vec<2> jump(1.5, -1.0);
  std::vector<double> onset_error;
  Vec<2> mean_jump = Vec<2>::Zero();
  const int runs = 400;
  for (int r = 0; r < runs; ++r) {
    d.reset();
    for (int k = 0; k < 20; ++k) d.add(Vec<2>(z(), z()));
    int after = 0;
    bool alarm = false;
    while (!alarm && after < 40) {
      alarm = d.add(Vec<2>(z(), z()) + jump).alarm;
      ++after;
    }
    ASSERT_TRUE(alarm);
    onset_error.push_back(static_cast<double>(d.onset_samples_back()) - after);
    mean_jump += d.jump() / runs;
  }
  std::sort(onset_error.begin(), onset_error.end());
  EXPECT_LE(std::abs(onset_error[runs / 2]), 1.0);  // the median onset within a sample
  // An alarm comes when the noise adds to the jump: the estimate at the alarm is biased up
  // (measured +14% and +15% over these 400); its direction is the jump's.
  EXPECT_NEAR(mean_jump.x() / jump.x(), 1.0, 0.3);
  EXPECT_NEAR(mean_jump.y() / jump.y(), 1.0, 0.3);
}

TEST(Detectors, GivenANonFiniteSampleThenItIsRefusedAndTheStateIsKept) {
  CusumDetector a(1.0, kRate), b(1.0, kRate);
  SprtDetector s(1.0, kRate), t(1.0, kRate);
  WindowedChiSquareDetector w(1, 5, kRate), v(1, 5, kRate);
  GlrDetector<1> g(5, kRate), h(5, kRate);
  const ChiSquareDetector chi(1, kRate);
  for (const double x : {0.3, 1.2, -0.4}) {
    a.add(x), b.add(x), s.add(x), t.add(x), w.add(x * x), v.add(x * x), g.add(Vec<1>(x)), h.add(Vec<1>(x));
  }
  for (const double bad : {NAN, INFINITY}) {
    EXPECT_EQ(a.add(bad).status, Status::InvalidInput);
    EXPECT_EQ(s.add(bad).status, Status::InvalidInput);
    EXPECT_EQ(w.add(bad).status, Status::InvalidInput);
    EXPECT_EQ(g.add(Vec<1>(bad)).status, Status::InvalidInput);
    EXPECT_EQ(chi.add(bad).status, Status::InvalidInput);
  }
  EXPECT_EQ(chi.add(-1.0).status, Status::InvalidInput);  // a NIS is never negative
  EXPECT_EQ(a.add(0.9).statistic, b.add(0.9).statistic);
  EXPECT_EQ(s.add(0.9).statistic, t.add(0.9).statistic);
  EXPECT_EQ(w.add(0.81).statistic, v.add(0.81).statistic);
  EXPECT_EQ(g.add(Vec<1>(0.9)).statistic, h.add(Vec<1>(0.9)).statistic);
}

TEST(Detectors, GivenAnImpossibleFalseAlarmRateThenConstructionThrows) {
  EXPECT_THROW(ChiSquareDetector(1, 0.0), std::invalid_argument);
  EXPECT_THROW(CusumDetector(1.0, 1.5), std::invalid_argument);
  EXPECT_THROW(CusumDetector(0.0, kRate), std::invalid_argument);
  EXPECT_THROW(SprtDetector(1.0, NAN), std::invalid_argument);
  EXPECT_THROW(SprtDetector(20.0, kRate), std::invalid_argument);  // boundaries within an overshoot
  EXPECT_THROW(WindowedChiSquareDetector(1, 0, kRate), std::invalid_argument);
  EXPECT_THROW(WindowedChiSquareDetector(1, 2000, kRate), std::invalid_argument);
  EXPECT_THROW((GlrDetector<2, 8>(0, kRate)), std::invalid_argument);
  EXPECT_THROW(per_sample_false_alarm(1.0, 0.0), std::invalid_argument);
  EXPECT_NEAR(per_sample_false_alarm(1.0, 5.0), 1.0 / 18000.0, 1e-18);
}

}  // namespace test_detectors
}  // namespace uavkf::fdi
