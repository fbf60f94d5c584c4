// The evaluation layer's consistency numbers: the NEES of a known Gaussian error sample, the
// chi-square intervals against closed-form values, one run's score and the verdict boundaries.
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "uavkf/eval/estimator_family.hpp"
#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/rmse.hpp"
#include "uavkf/eval/run_aggregates.hpp"
#include "uavkf/eval/run_consistency.hpp"
#include "uavkf/eval/verdict.hpp"

namespace uavkf::eval {
namespace test_consistency_metrics {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- NEES -----------------------------------------------------------------------------

TEST(Nees, IsTheQuadraticFormOfTheInverseCovariance) {
  const Mat<2, 2> P = Vec<2>{1.0, 4.0}.asDiagonal();
  EXPECT_NEAR(nees(Vec<2>{1.0, 2.0}, P), 1.0 + 1.0, 1e-15);
  // A full covariance: eᵀ P⁻¹ e with P⁻¹ in closed form, [a b; b c]⁻¹ = [c −b; −b a] / (ac − b²).
  const Mat<2, 2> Q{{2.0, 0.5}, {0.5, 1.0}};
  const Vec<2> e{0.3, -1.2};
  const double expected = (1.0 * e(0) * e(0) - 2 * 0.5 * e(0) * e(1) + 2.0 * e(1) * e(1)) / (2.0 - 0.25);
  EXPECT_NEAR(nees(e, Q), expected, 1e-14);
  // Blocks and expressions are taken as they are.
  const Mat<4, 4> big = Vec<4>{1.0, 4.0, 9.0, 16.0}.asDiagonal();
  EXPECT_NEAR(nees(Vec<4>::Ones().head<2>(), big.topLeftCorner<2, 2>()), 1.25, 1e-15);
}

TEST(Nees, IsNaNWhenTheCovarianceIsNotPositiveDefinite) {
  EXPECT_TRUE(std::isnan(nees(Vec<2>{1.0, 0.0}, Mat<2, 2>{{1.0, 0.0}, {0.0, -1.0}})));
  EXPECT_TRUE(std::isnan(nees(Vec<2>{1.0, 0.0}, Mat<2, 2>{{1.0, kNaN}, {kNaN, 1.0}})));
  EXPECT_TRUE(std::isnan(nees(Vec<2>{1.0, 0.0}, Mat<2, 2>::Zero())));
}

// e ~ N(0, P) for a fixed non-diagonal P: the NEES is chi-square(4). 400 runs × 50 steps:
// the grand mean of the 20 000 draws lies inside the two-sided 99.9% interval of
// chi-square(4·20000)/20000 ([3.95, 4.05]), and the per-step averages inside the 95% interval
// of chi-square(4·400)/400 at ≥ 43 of the 50 steps (Binomial(50, 0.95): 47.5 ± 1.5).
TEST(Nees, AveragesToTheDimensionOverGaussianErrors) {
  constexpr int kRuns = 400, kSteps = 50, kDim = 4;
  std::mt19937_64 g(2026);
  const Mat<kDim, kDim> P = test::random_spd<kDim>(kDim, 2.0);
  MonteCarloAverage average;
  for (int r = 0; r < kRuns; ++r) {
    std::vector<double> run(kSteps);
    for (double& x : run) x = nees(test::sample<kDim>(Vec<kDim>::Zero(), P, g), P);
    average.add_run(run);
  }
  ASSERT_EQ(average.runs(), kRuns);
  ASSERT_EQ(average.steps(), static_cast<std::size_t>(kSteps));
  const AverageConsistency c = average.check(0.95, kDim);
  const ChiSquareInterval grand = average_chi_square_interval(0.999, kDim, kRuns * kSteps);
  EXPECT_GE(c.mean, grand.lower);
  EXPECT_LE(c.mean, grand.upper);
  EXPECT_GE(c.inside, 43) << "of " << c.steps << " inside [" << c.interval.lower << ", " << c.interval.upper
                          << "]";
  EXPECT_EQ(c.steps, kSteps);

  // A covariance twice too small doubles the NEES: far outside at every step.
  MonteCarloAverage overconfident;
  for (int r = 0; r < kRuns; ++r) {
    std::vector<double> run(kSteps);
    for (double& x : run) x = nees(test::sample<kDim>(Vec<kDim>::Zero(), P, g), Mat<kDim, kDim>(0.5 * P));
    overconfident.add_run(run);
  }
  EXPECT_EQ(overconfident.check(0.95, kDim).inside, 0);
  EXPECT_NEAR(overconfident.check(0.95, kDim).mean, 2.0 * kDim, 0.1 * kDim);
}

TEST(MonteCarloAverage, AveragesStepByStepAndChecksFromTheFirstStepAsked) {
  MonteCarloAverage a;
  a.add_run(std::vector<double>{1.0, 2.0, 30.0});
  a.add_run(std::vector<double>{3.0, 2.0, 10.0});
  EXPECT_EQ(a.averages(), (std::vector<double>{2.0, 2.0, 20.0}));
  const AverageConsistency c = a.check(0.95, 2, 1);  // steps 1, 2: averages 2 and 20
  EXPECT_EQ(c.steps, 2);
  EXPECT_EQ(c.inside, 1);  // chi-square(4)/2 95%: [0.24, 5.57]
  EXPECT_DOUBLE_EQ(c.mean, 11.0);
  EXPECT_DOUBLE_EQ(c.fraction_inside(), 0.5);
  EXPECT_THROW(a.add_run(std::vector<double>{1.0}), std::invalid_argument);
  EXPECT_THROW((void)a.check(0.95, 2, 3), std::invalid_argument);
  EXPECT_THROW((void)MonteCarloAverage{}.check(0.95, 2), std::invalid_argument);
}

// ---- chi-square intervals against closed forms -----------------------------------------
// chi-square(2) is exponential with mean 2: quantile(p) = −2 ln(1 − p). chi-square(4) has the
// CDF 1 − e^(−x/2) (1 + x/2).

double cdf_chi2_4(double x) { return 1.0 - std::exp(-0.5 * x) * (1.0 + 0.5 * x); }

TEST(ChiSquareIntervals, StepIntervalIsTheTwoAndAHalfPercentQuantiles) {
  const ChiSquareInterval two = step_interval_95(2);
  EXPECT_NEAR(two.lower, -2.0 * std::log(0.975), 1e-14);
  EXPECT_NEAR(two.upper, -2.0 * std::log(0.025), 1e-12);
  EXPECT_NEAR(two.lower, 0.0506356, 1e-7);
  EXPECT_NEAR(two.upper, 7.3777589, 1e-7);
  const ChiSquareInterval four = step_interval_95(4);
  EXPECT_NEAR(cdf_chi2_4(four.lower), 0.025, 1e-13);
  EXPECT_NEAR(cdf_chi2_4(four.upper), 0.975, 1e-13);
  EXPECT_THROW((void)step_interval_95(0), std::domain_error);
}

TEST(ChiSquareIntervals, MonteCarloIntervalIsOfTheAverageOfTheRuns) {
  // The average of 2 chi-square(1) draws is chi-square(2)/2; of 2 chi-square(2), chi-square(4)/2.
  const ChiSquareInterval one = average_chi_square_interval(0.9, 1, 2);
  EXPECT_NEAR(one.lower, -std::log(0.95), 1e-13);
  EXPECT_NEAR(one.upper, -std::log(0.05), 1e-12);
  const ChiSquareInterval two = average_chi_square_interval(0.99, 2, 2);
  EXPECT_NEAR(cdf_chi2_4(2.0 * two.lower), 0.005, 1e-13);
  EXPECT_NEAR(cdf_chi2_4(2.0 * two.upper), 0.995, 1e-13);
  // More runs narrow the interval around the dimension.
  const ChiSquareInterval many = average_chi_square_interval(0.95, 4, 200), single = step_interval_95(4);
  EXPECT_LT(many.upper - many.lower, 0.1 * (single.upper - single.lower));
  EXPECT_LT(many.lower, 4.0);
  EXPECT_GT(many.upper, 4.0);
}

// ---- one run ----------------------------------------------------------------------------

TEST(RunConsistency, ScoresStepsUpdatesAndFailures) {
  RunConsistency r(1);  // chi-square(1) 95%: [0.00098, 5.02]
  EXPECT_TRUE(std::isnan(r.mean_nees()));
  EXPECT_TRUE(std::isnan(r.fraction_inside()));
  EXPECT_TRUE(std::isnan(r.mean_nis()));
  r.add_nees(0.5);
  r.add_nees(6.0);
  r.add_nees(kNaN);  // a covariance that was not positive definite
  r.add_nees(0.0001);
  EXPECT_EQ(r.steps(), 4);
  EXPECT_EQ(r.covariance_failures(), 1);
  EXPECT_DOUBLE_EQ(r.mean_nees(), (0.5 + 6.0 + 0.0001) / 3);
  EXPECT_DOUBLE_EQ(r.fraction_inside(), 0.25);
  r.add_nis(1.0);
  r.add_nis(kNaN);  // a step without a measurement
  r.add_nis(3.0);
  EXPECT_DOUBLE_EQ(r.mean_nis(), 2.0);
}

TEST(RunConsistency, InsideIsInclusiveOfTheBounds) {
  const ChiSquareInterval i = step_interval_95(3);
  RunConsistency r(3);
  r.add_nees(i.lower);
  r.add_nees(i.upper);
  r.add_nees(std::nextafter(i.upper, 1e9));
  EXPECT_DOUBLE_EQ(r.fraction_inside(), 2.0 / 3.0);
}

// ---- run metrics --------------------------------------------------------------------

TEST(RunMetrics, RmseIsOfTheErrorNormAndAggregatesSkipMissingRuns) {
  Rmse rmse;
  EXPECT_TRUE(std::isnan(rmse.value()));
  rmse.add(Vec<2>{3.0, 4.0});  // ‖e‖ = 5
  rmse.add(Vec<2>{0.0, 0.0});
  rmse.add(-5.0);
  EXPECT_DOUBLE_EQ(rmse.value(), std::sqrt(50.0 / 3.0));
  EXPECT_EQ(rmse.count(), 3u);

  FiniteMean m;
  EXPECT_TRUE(std::isnan(m.value()));
  for (double x : {1.0, kNaN, 4.0, std::numeric_limits<double>::infinity()}) m.add(x);
  EXPECT_DOUBLE_EQ(m.value(), 2.5);
  EXPECT_DOUBLE_EQ(finite_median({3.0, kNaN, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(finite_median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(finite_median({kNaN})));
}

// ---- verdicts ---------------------------------------------------------------------------

Verdict verdict_of(double mean_nees, double inside, int failures = 0, int dof = 4) {
  return consistency_verdict({mean_nees, inside, failures}, dof);
}

TEST(Verdict, BoundariesAreTheRatiosAndTheFractionInside) {
  EXPECT_EQ(verdict_of(4.0, 0.95), Verdict::Consistent);
  // NEES/n = 1.5 is still not overconfident; a hair above is.
  EXPECT_EQ(verdict_of(1.5 * 4, 0.95), Verdict::Consistent);
  EXPECT_EQ(verdict_of(std::nextafter(1.5 * 4, 1e9), 0.95), Verdict::Overconfident);
  // NEES/n = 1/1.5 is still not pessimistic; a hair below is.
  EXPECT_EQ(verdict_of(kPessimisticRatio, 0.95, 0, 1), Verdict::Consistent);
  EXPECT_EQ(verdict_of(std::nextafter(kPessimisticRatio, 0.0), 0.95, 0, 1), Verdict::Pessimistic);
  // 85% of the steps inside is consistent; fewer is not.
  EXPECT_EQ(verdict_of(4.0, 0.85), Verdict::Consistent);
  EXPECT_EQ(verdict_of(4.0, std::nextafter(0.85, 0.0)), Verdict::Inconsistent);
  // The ratio decides before the fraction inside, and a failure before anything.
  EXPECT_EQ(verdict_of(100.0, 0.0), Verdict::Overconfident);
  EXPECT_EQ(verdict_of(4.0, 0.95, 1), Verdict::Diverged);
  EXPECT_EQ(verdict_of(kNaN, kNaN, 1), Verdict::Diverged);
  EXPECT_EQ(verdict_of(kNaN, kNaN), Verdict::NoCovariance);
}

TEST(Verdict, WordsAreTheTables) {
  EXPECT_EQ(to_string(Verdict::Consistent), "consistent");
  EXPECT_EQ(to_string(Verdict::Inconsistent), "inconsistent");
  EXPECT_EQ(to_string(Verdict::Overconfident), "overconfident");
  EXPECT_EQ(to_string(Verdict::Pessimistic), "pessimistic");
  EXPECT_EQ(to_string(Verdict::Diverged), "diverged");
  EXPECT_EQ(to_string(Verdict::NoCovariance), "no covariance");
}

TEST(EstimatorFamily, WordsAreTheTablesAndThePlainOnesAreKfAndEkf) {
  EXPECT_EQ(to_string(EstimatorFamily::Kf), "KF");
  EXPECT_EQ(to_string(EstimatorFamily::AdaptiveUkf), "adaptive UKF");
  EXPECT_EQ(to_string(EstimatorFamily::RobustParameters), "robust (parameters)");
  EXPECT_EQ(to_string(EstimatorFamily::Complementary), "complementary");
  EXPECT_EQ(to_string(EstimatorFamily::Truth), "truth");
  EXPECT_TRUE(is_plain(EstimatorFamily::Kf));
  EXPECT_TRUE(is_plain(EstimatorFamily::Ekf));
  EXPECT_FALSE(is_plain(EstimatorFamily::Ukf));
  EXPECT_FALSE(is_plain(EstimatorFamily::Robust));
  EXPECT_FALSE(is_plain(EstimatorFamily::Truth));
}

}  // namespace test_consistency_metrics
}  // namespace uavkf::eval
