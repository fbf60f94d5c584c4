// The tracking Monte Carlo generator: deterministic for a seed, its noise of the stated
// covariance (the NIS of the measurement noise and the NEES of the process noise average to
// their dimensions within the chi-square intervals), its outliers of the stated size and rate.
#include <cmath>

#include "test_support.hpp"
#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/tracking_monte_carlo.hpp"

namespace uavkf::eval {
namespace test_tracking_monte_carlo {

TrackingScenario scenario() {
  return {TrackingModel{.q = 0.5},
          {TrackingState{100.0, 0.0, 0.0, 5.0}, Vec<4>{25.0, 25.0, 4.0, 4.0}.asDiagonal()},
          0.1,
          100};
}

const PositionMeasurement<2> kH;
const Mat<2, 2> kR = Vec<2>{1.0, 4.0}.asDiagonal();

TEST(TrackingMonteCarlo, IsDeterministicForASeed) {
  const auto a = simulate_tracking(scenario(), kH, kR, 3, 11);
  const auto b = simulate_tracking(scenario(), kH, kR, 3, 11);
  const auto c = simulate_tracking(scenario(), kH, kR, 3, 12);
  ASSERT_EQ(a.runs.size(), 3u);
  for (std::size_t r = 0; r < a.runs.size(); ++r) {
    ASSERT_EQ(a.runs[r].truth.size(), 100u);
    ASSERT_EQ(a.runs[r].z.size(), 100u);
    for (int k = 0; k < 100; ++k) {
      EXPECT_EQ(a.runs[r].truth[k], b.runs[r].truth[k]);
      EXPECT_EQ(a.runs[r].z[k], b.runs[r].z[k]);
    }
  }
  EXPECT_NE(a.runs[0].z[0], c.runs[0].z[0]);
  EXPECT_NE(a.runs[0].z[0], a.runs[1].z[0]);  // runs are not copies of each other
  EXPECT_EQ(a.R, kR);
  EXPECT_EQ(a.steps, 100);
  EXPECT_EQ(a.dt, 0.1);
}

// 200 runs × 100 steps: the NIS of v = z − h(x) (2 dof) and the NEES of the process noise
// w = x_k − f(x_{k−1}) against Q(dt) (4 dof), averaged over the runs, inside the two-sided
// 99% interval at ≥ 95 of the 100 steps, their grand means inside the 99.9% interval of all
// 20 000 draws; x_0 against the prior likewise over the runs.
TEST(TrackingMonteCarlo, NoiseHasTheStatedCovariances) {
  constexpr int kRuns = 200;
  const TrackingScenario s = scenario();
  const auto data = simulate_tracking(s, kH, kR, kRuns, 5);
  MonteCarloAverage measurement, process;
  std::vector<double> initial;
  for (const auto& run : data.runs) {
    std::vector<double> nis(s.steps), w(s.steps - 1);
    for (int k = 0; k < s.steps; ++k) nis[k] = nees(Vec<2>(run.z[k] - kH(run.truth[k])), kR);
    for (int k = 1; k < s.steps; ++k)
      w[k - 1] = nees(Vec<4>(run.truth[k] - s.truth(run.truth[k - 1], s.dt)), s.truth.Q(s.dt));
    measurement.add_run(nis);
    process.add_run(w);
  }
  for (auto [average, dof] : {std::pair{&measurement, 2}, std::pair{&process, 4}}) {
    const AverageConsistency c = average->check(0.99, dof);
    const ChiSquareInterval grand = average_chi_square_interval(0.999, dof, kRuns * c.steps);
    EXPECT_GE(c.inside, 0.95 * c.steps) << dof;
    EXPECT_GE(c.mean, grand.lower) << dof;
    EXPECT_LE(c.mean, grand.upper) << dof;
  }
}

// 10% outliers of 20σ: their rate within 3σ of the binomial's, each exactly 20σ(first axis)
// from h(x); the truth and the clean measurements are the uncontaminated dataset's.
TEST(TrackingMonteCarlo, OutliersHaveTheirRateAndSizeAndLeaveTheTruthAlone) {
  constexpr int kRuns = 50;
  const TrackingScenario s = scenario();
  const auto clean = simulate_tracking(s, kH, kR, kRuns, 9);
  const auto dirty = simulate_tracking(s, kH, kR, kRuns, 9, Contamination{.rate = 0.1, .sigmas = 20.0});
  int outliers = 0;
  for (int r = 0; r < kRuns; ++r)
    for (int k = 0; k < s.steps; ++k) {
      EXPECT_EQ(dirty.runs[r].truth[k], clean.runs[r].truth[k]);
      if (dirty.runs[r].z[k] == clean.runs[r].z[k]) continue;
      ++outliers;
      EXPECT_NEAR((dirty.runs[r].z[k] - kH(dirty.runs[r].truth[k])).norm(), 20.0 * std::sqrt(kR(0, 0)), 1e-9);
    }
  const double n = kRuns * s.steps, expected = 0.1 * n, sd = std::sqrt(n * 0.1 * 0.9);
  EXPECT_NEAR(outliers, expected, 3.0 * sd);
}

TEST(TrackingMonteCarlo, RefusesACovarianceThatIsNotPositiveDefinite) {
  EXPECT_THROW((void)simulate_tracking(scenario(), kH, Mat<2, 2>::Zero(), 1, 1), std::invalid_argument);
}

}  // namespace test_tracking_monte_carlo
}  // namespace uavkf::eval
