// Adaptive noise estimation (Sage–Husa, covariance matching, VB-AKF, the adaptive UKF and
// robust + adaptive) and fading memory, over the KF and UKF.
//
// The acceptance case: R told 10x wrong (too large and too small), 100 Monte Carlo runs of
// 400 steps. An estimator "comes within 10%" at the first step after which the Monte Carlo
// mean of every diagonal element of R̂ stays within 10% of the true 1 m²; a single run's R̂
// scatters around that mean by its window's sampling error (printed). Consistency: the
// per-step ANEES over the last 100 steps lies in the two-sided 95% interval at ≥ 85% of the
// steps (Binomial(100, 0.95) has mean 95, sd 2.2; R̂'s own sampling error adds a few %).
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <span>
#include <string>

#include "filters/tracking_monte_carlo.hpp"

namespace uavkf {
namespace test_adaptive_noise {

using test::TrackingSetup;

constexpr int kSteps = 400;

struct AdaptiveResult {
  int within_10_percent_at = -1;  ///< first step from which the MC-mean R̂ stays within 10%
  double final_mean = 0.0;        ///< MC-mean R̂(0,0) at the last step
  double final_spread = 0.0;      ///< its standard deviation over runs
  int anees_inside = 0;           ///< of the last 100 steps
  bool always_psd = true;
  bool estimate_always_pd = true;
};

template <class Filter, class MakePolicy, class Estimate>
AdaptiveResult run_adaptive(const Filter& filter, double told_scale, MakePolicy make_policy,
                            Estimate estimate, double outlier_rate = 0.0) {
  TrackingSetup s;
  s.steps = kSteps;
  s.outlier_rate = outlier_rate;
  const auto runs = test::simulate_tracking(s);
  std::vector<double> mean00(kSteps, 0.0), mean11(kSteps, 0.0);
  double last_sq = 0.0;
  bool pd = true;
  const auto n = static_cast<double>(runs.size());
  const auto scores = test::run_tracking(filter, s, runs, Mat<2, 2>(told_scale * Mat<2, 2>::Identity()),
                                         make_policy, [&](int k, const auto& policy) {
                                           const Mat<2, 2> R = estimate(policy);
                                           mean00[k] += R(0, 0) / n;
                                           mean11[k] += R(1, 1) / n;
                                           pd = pd && R.llt().info() == Eigen::Success && R(0, 0) > 0.0;
                                           if (k == kSteps - 1) last_sq += R(0, 0) * R(0, 0) / n;
                                         });
  AdaptiveResult out;
  out.always_psd = scores.always_psd;
  out.estimate_always_pd = pd;
  for (int k = kSteps - 1; k >= 0; --k) {
    if (std::abs(mean00[k] - 1.0) > 0.1 || std::abs(mean11[k] - 1.0) > 0.1) break;
    out.within_10_percent_at = k + 1;
  }
  out.final_mean = mean00.back();
  out.final_spread = std::sqrt(std::max(0.0, last_sq - out.final_mean * out.final_mean));
  out.anees_inside = scores.nees.check(0.95, 4, kSteps - 100).inside;
  return out;
}

void expect_adapts(const AdaptiveResult& r, int within_steps, const std::string& name) {
  std::printf("%-22s within 10%% from step %3d, final R̂ %.3f ± %.3f (runs), ANEES inside %d/100\n",
              name.c_str(), r.within_10_percent_at, r.final_mean, r.final_spread, r.anees_inside);
  EXPECT_GT(r.within_10_percent_at, 0) << name;
  EXPECT_LE(r.within_10_percent_at, within_steps) << name;
  EXPECT_GE(r.anees_inside, 85) << name;
  EXPECT_TRUE(r.always_psd) << name;
  EXPECT_TRUE(r.estimate_always_pd) << name;
}

const ConstantVelocity<2> kModel{.q = 0.5};

// The defaults: forgetting 0.98 (about 50 updates of memory), a window of 50.
auto sage_husa() { return SageHusaNoise<2>(); }
auto covariance_matching() { return CovarianceMatchingNoise<2>(); }
auto vb() { return VbAdaptiveNoise<2>(); }
auto estimate_of = [](const auto& policy) -> Mat<2, 2> { return policy.estimate(); };

class AdaptiveNoise : public ::testing::TestWithParam<double> {};

// Stated step counts: the slower of the two directions as measured (10x / 0.1x: SageHusa 40 /
// 204, CovMatch 117 / 85, VB 174 / 40, AUKF 40 / 204 steps), rounded up to the next 50. A
// too-small R̂ is slower for Sage–Husa: its early, overconfident P biases ν νᵀ − Pzz upwards.
TEST_P(AdaptiveNoise, EstimateComesWithinTenPercentAndNeesReturnsInsideBounds) {
  const double told = GetParam();
  const Kf kf{kModel};
  const Ukf ukf{kModel};
  const std::string tag = " (R told " + std::to_string(told).substr(0, 4) + "x)";
  expect_adapts(run_adaptive(kf, told, sage_husa, estimate_of), 250, "SageHusa-KF" + tag);
  expect_adapts(run_adaptive(kf, told, covariance_matching, estimate_of), 150, "CovMatch-KF" + tag);
  expect_adapts(run_adaptive(kf, told, vb, estimate_of), 200, "VB-AKF" + tag);
  expect_adapts(run_adaptive(ukf, told, sage_husa, estimate_of), 250, "AUKF" + tag);
}

INSTANTIATE_TEST_SUITE_P(TenTimesWrong, AdaptiveNoise, ::testing::Values(10.0, 0.1));

// 10% of the measurements are 20σ outliers and R is told 10x too large: Sage–Husa alone
// learns the outliers into R̂ (E[ν²] grows by 0.1·400σ²), the robust + adaptive composition
// does not and still comes within 10% (measured: from step 252; 22x the truth for Sage–Husa).
TEST(RobustAdaptive, LearnsRDespiteOutliers) {
  const Kf kf{kModel};
  using Policy = RobustAdaptive<SageHusaNoise<2>, HuberWeighting>;
  const auto robust = run_adaptive(
      kf, 10.0, [] { return Policy(); }, [](const Policy& p) { return p.adaptive().estimate(); }, 0.1);
  const auto plain = run_adaptive(kf, 10.0, sage_husa, estimate_of, 0.1);
  std::printf(
      "with 10%% outliers: Huber-SageHusa R̂ %.3f (within 10%% from step %d), "
      "SageHusa R̂ %.3f (truth 1)\n",
      robust.final_mean, robust.within_10_percent_at, plain.final_mean);
  EXPECT_GT(plain.final_mean, 5.0);
  EXPECT_NEAR(robust.final_mean, 1.0, 0.1);
  EXPECT_GT(robust.within_10_percent_at, 0);
  EXPECT_LE(robust.within_10_percent_at, 300);
  EXPECT_TRUE(robust.always_psd);
}

// With P₀ huge, ν νᵀ − Pzz is strongly indefinite in the first updates: the safeguard must
// fall back to the residual form and keep R̂ positive definite.
TEST(SageHusaNoise, SafeguardKeepsTheEstimatePositiveDefinite) {
  const Kf kf{kModel};
  Gaussian<Vec<4>> b{Vec<4>::Zero(), 1e4 * Mat<4, 4>::Identity()};
  SageHusaNoise<2> policy(0.9);
  std::mt19937_64 g(5);
  const PositionMeasurement<2> h;
  for (int k = 0; k < 50; ++k) {
    ASSERT_EQ(kf.predict(b, 0.1), Status::Accepted);
    ASSERT_EQ(kf.update(b, h, test::randn<2>(2, g), Mat<2, 2>::Identity(), policy).status, Status::Accepted);
    EXPECT_EQ(policy.estimate().llt().info(), Eigen::Success) << "step " << k;
  }
  EXPECT_GT(policy.safeguard_fallbacks(), 0);
}

// The innovation-form window estimator on a static scalar: the average of (ν νᵀ − Pzz) over
// exactly the last
// `window` updates, recomputed here from the reports.
TEST(CovarianceMatchingNoise, IsTheWindowAverageOfInnovationMinusPredictedCovariance) {
  const Kf kf{LinearProcess<1>{Mat<1, 1>::Identity(), Mat<1, 1>{0.01}}};
  CovarianceMatchingNoise<1> policy(8, MatchingForm::Innovation);
  Gaussian<Vec<1>> b{Vec<1>::Zero(), Mat<1, 1>{1.0}};
  std::mt19937_64 g(9);
  std::vector<double> d;
  for (int k = 0; k < 30; ++k) {
    ASSERT_EQ(kf.predict(b, 1.0), Status::Accepted);
    const Mat<1, 1> R_used = k < 8 ? Mat<1, 1>{4.0} : policy.estimate();
    const auto report = kf.update(b, LinearObservation<1, 1>{Mat<1, 1>::Identity()},
                                  Vec<1>{3.0 * test::randn<1>(1, g)(0)}, Mat<1, 1>{4.0}, policy);
    d.push_back(report.innovation(0) * report.innovation(0) - (report.S(0, 0) - R_used(0, 0)));
    if (k >= 7) {
      double avg = 0.0;
      for (int j = k - 7; j <= k; ++j) avg += d[j] / 8.0;
      if (avg > 0.0) {
        EXPECT_NEAR(policy.estimate()(0, 0), avg, 1e-12) << "step " << k;
      }
    }
  }
}

// ---- fading memory --------------------------------------------------------------------
TEST(FadingMemory, FactorOneIsThePlainPredictionAndLambdaScalesTheCovariance) {
  const Kf kf{kModel};
  const Gaussian<Vec<4>> start{Vec<4>{1, 2, 3, 4}, test::random_spd<4>()};
  Gaussian<Vec<4>> a = start, b = start, c = start;
  apply_fading_memory(b, 1.0);
  ASSERT_EQ(kf.predict(a, 0.1), Status::Accepted);
  ASSERT_EQ(kf.predict(b, 0.1), Status::Accepted);
  EXPECT_EQ(a.cov, b.cov);
  apply_fading_memory(c, 2.0);
  ASSERT_EQ(kf.predict(c, 0.1), Status::Accepted);
  const Mat<4, 4> F = kModel.F(0.1);
  const Mat<4, 4> expected = 2.0 * F * start.cov * F.transpose() + kModel.Q(0.1);
  EXPECT_LT(test::max_abs_diff(c.cov, expected), 1e-12);  // P⁻ = λ F P Fᵀ + Q
}

// Model error: the filter's q is 100x too small for the truth. Adaptive fading (λ from the
// innovations) keeps the filter from locking onto its own prediction.
TEST(FadingMemory, AdaptiveFadingReducesTheErrorUnderModelMismatch) {
  TrackingSetup s;
  s.model.q = 5.0;  // truth manoeuvres more than the filter believes
  const auto runs = test::simulate_tracking(s);
  const Kf wrong{ConstantVelocity<2>{.q = 0.05}};
  const Kf right{ConstantVelocity<2>{.q = 5.0}};
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  const PositionMeasurement<2> h;
  double sq_plain = 0.0, sq_fading = 0.0;
  for (const auto& run : runs) {
    Gaussian<Vec<4>> plain = s.prior, faded = s.prior;
    AdaptiveFading<2> fading;
    for (int k = 0; k < s.steps; ++k) {
      ASSERT_EQ(wrong.predict(plain, s.dt), Status::Accepted);
      ASSERT_EQ(wrong.update(plain, h, run.z[k], R).status, Status::Accepted);
      apply_fading_memory(faded, fading.factor());
      ASSERT_EQ(wrong.predict(faded, s.dt), Status::Accepted);
      ASSERT_EQ(wrong.update(faded, h, run.z[k], R, fading).status, Status::Accepted);
      sq_plain += (run.truth[k] - plain.mean).head<2>().squaredNorm();
      sq_fading += (run.truth[k] - faded.mean).head<2>().squaredNorm();
    }
  }
  const double n = static_cast<double>(runs.size() * s.steps);
  const double matched = test::run_tracking(right, s, runs, R, [] { return Standard{}; }).rmse;
  std::printf("q 100x too small: KF %.3f m, AdaptiveFading-KF %.3f m, KF with the true q %.3f m\n",
              std::sqrt(sq_plain / n), std::sqrt(sq_fading / n), matched);
  EXPECT_LT(std::sqrt(sq_fading / n), 0.8 * std::sqrt(sq_plain / n));
}

// ---- per row, in update_sequential ------------------------------------------------------
// Every hook runs per whitened row (R̃ = 1), so an adaptive policy per row learns a scale on
// its row's nominal noise. One row with R = 4: the sequential update with SageHusaNoise<1>
// is the batch update with SageHusaNoise<1> to rounding, its estimate the batch one / 4.
TEST(SequentialAdaptive, OneRowEqualsTheBatchUpdateWithItsEstimateOnTheNominalScale) {
  const Kf kf{kModel};
  const LinearObservation<1, 4> x_only{PositionMeasurement<2>{}.H().topRows<1>()};
  const Mat<1, 1> R{4.0};
  TrackingSetup s;
  const auto runs = test::simulate_tracking(s);
  Gaussian<Vec<4>> batch = s.prior, sequential = s.prior;
  SageHusaNoise<1> batch_policy, row_policy;
  for (int k = 0; k < s.steps; ++k) {
    ASSERT_EQ(kf.predict(batch, s.dt), Status::Accepted);
    ASSERT_EQ(kf.predict(sequential, s.dt), Status::Accepted);
    const Vec<1> z{runs[0].z[k](0)};
    ASSERT_EQ(kf.update(batch, x_only, z, R, batch_policy).status, Status::Accepted);
    ASSERT_EQ(kf.update_sequential(sequential, x_only, z, R, row_policy).status, Status::Accepted);
  }
  EXPECT_LT(test::max_abs_diff(sequential.mean, batch.mean), 1e-9);
  EXPECT_LT(test::max_abs_diff(sequential.cov, batch.cov), 1e-12);
  EXPECT_NEAR(4.0 * row_policy.estimate()(0, 0), batch_policy.estimate()(0, 0), 1e-10);
}

// R told 10x too large (10 m² per axis, truth 1 m²), 100 runs of 400 steps: the per-row
// Sage–Husa scales reach the true 0.1 (MC mean within 10%; measured 0.1017 and 0.0993).
TEST(SequentialAdaptive, PerRowSageHusaLearnsAWrongScaleOfR) {
  const Kf kf{kModel};
  const PositionMeasurement<2> h;
  const Mat<2, 2> R_told = 10.0 * Mat<2, 2>::Identity();
  TrackingSetup s;
  s.steps = kSteps;
  const auto runs = test::simulate_tracking(s);
  Vec<2> mean_scale = Vec<2>::Zero();
  bool psd = true;
  for (const test::TrackingRun& run : runs) {
    Gaussian<Vec<4>> b = s.prior;
    std::array<SageHusaNoise<1>, 2> rows;
    for (int k = 0; k < s.steps; ++k) {
      ASSERT_EQ(kf.predict(b, s.dt), Status::Accepted);
      const auto r = kf.update_sequential(b, h, run.z[k], R_told, std::span(rows));
      ASSERT_EQ(r.fused, 2);
      psd = psd && is_symmetric_psd(b.cov);
    }
    for (int i = 0; i < 2; ++i) mean_scale(i) += rows[i].estimate()(0, 0) / static_cast<double>(runs.size());
  }
  std::printf("per-row Sage-Husa scale on the told R: %.4f, %.4f (truth 0.1)\n", mean_scale(0),
              mean_scale(1));
  EXPECT_NEAR(mean_scale(0), 0.1, 0.01);
  EXPECT_NEAR(mean_scale(1), 0.1, 0.01);
  EXPECT_TRUE(psd);
}

// ---- invalid input ----------------------------------------------------------------------
TEST(AdaptiveNoise, InvalidInputLeavesBeliefAndEstimateUntouched) {
  const Kf kf{kModel};
  const PositionMeasurement<2> h;
  Gaussian<Vec<4>> b{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  SageHusaNoise<2> policy;
  ASSERT_EQ(kf.update(b, h, Vec<2>{0.5, -0.5}, Mat<2, 2>::Identity(), policy).status, Status::Accepted);
  const auto before = b;
  const Mat<2, 2> estimate = policy.estimate();
  const Vec<2> bad{std::numeric_limits<double>::infinity(), 0.0};
  EXPECT_EQ(kf.update(b, h, bad, Mat<2, 2>::Identity(), policy).status, Status::InvalidInput);
  EXPECT_EQ(b.mean, before.mean);
  EXPECT_EQ(b.cov, before.cov);
  EXPECT_EQ(policy.estimate(), estimate);
}

}  // namespace test_adaptive_noise
}  // namespace uavkf
