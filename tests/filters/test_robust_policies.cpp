// Outlier-robust correction policies (gate, Huber, Student-t, Hajiyev–Soken scaling) over
// the KF, EKF and UKF: closed-form checks of each policy, and the Monte Carlo outlier case.
#include <cmath>
#include <cstdio>
#include <limits>

#include "filters/tracking_monte_carlo.hpp"

namespace uavkf {
namespace test_robust_policies {

using test::TrackingSetup;

const PositionMeasurement<2> kH;
const ConstantVelocity<2> kModel{.q = 0.5};

Gaussian<Vec<4>> some_prior() {
  return {Vec<4>{1.0, -2.0, 0.5, 0.3}, Vec<4>{4.0, 3.0, 1.0, 1.0}.asDiagonal()};
}

// ---- the Monte Carlo outlier case (the acceptance figures) ----------------------
// 100 runs × 200 steps, σ = 1 m; 10% of the measurements replaced by 20σ outliers. The
// filters start from an initialisation at the sensor's accuracy (1 m, 1 m/s): from a 5 m-wide
// prior an early 20 m outlier is only 4 prior-σ off and no policy can tell it from the truth
// (measured with P0 = diag(25, 25, 4, 4): best robust 1.51x KF clean, the Gated-KF).
TEST(RobustPolicies, OutlierRobustFiltersKeepCleanDataAccuracy) {
  TrackingSetup clean;
  clean.prior.cov = Mat<4, 4>::Identity();
  TrackingSetup dirty = clean;
  dirty.outlier_rate = 0.1;
  const auto clean_runs = test::simulate_tracking(clean);
  const auto dirty_runs = test::simulate_tracking(dirty);
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  const Kf kf{kModel};
  const Ekf ekf{kModel};
  const Ukf ukf{kModel};

  const double kf_clean = test::run_tracking(kf, clean, clean_runs, R, [] { return Standard{}; }).rmse;
  const double kf_dirty = test::run_tracking(kf, dirty, dirty_runs, R, [] { return Standard{}; }).rmse;
  struct Row {
    const char* name;
    test::TrackingScores s;
  };
  const Row rows[] = {
      {"Gated-KF", test::run_tracking(kf, dirty, dirty_runs, R, [] { return ChiSquareGate{}; })},
      {"Gated-UKF", test::run_tracking(ukf, dirty, dirty_runs, R, [] { return ChiSquareGate{}; })},
      {"Huber-KF", test::run_tracking(kf, dirty, dirty_runs, R, [] { return HuberWeighting{}; })},
      {"Huber-EKF", test::run_tracking(ekf, dirty, dirty_runs, R, [] { return HuberWeighting{}; })},
      {"Huber-UKF", test::run_tracking(ukf, dirty, dirty_runs, R, [] { return HuberWeighting{}; })},
      {"StudentT-KF", test::run_tracking(kf, dirty, dirty_runs, R, [] { return StudentTWeighting{}; })},
      {"StudentT-UKF", test::run_tracking(ukf, dirty, dirty_runs, R, [] { return StudentTWeighting{}; })},
      {"HajiyevSoken-KF", test::run_tracking(kf, dirty, dirty_runs, R, [] { return FaultNoiseScaling{}; })},
  };
  std::printf("KF clean %.3f m, KF contaminated %.3f m\n", kf_clean, kf_dirty);
  double best = std::numeric_limits<double>::infinity();
  for (const Row& r : rows) {
    std::printf("%-16s contaminated %.3f m (%.2fx KF clean)\n", r.name, r.s.rmse, r.s.rmse / kf_clean);
    EXPECT_TRUE(r.s.always_psd) << r.name;
    EXPECT_LT(r.s.rmse, kf_dirty) << r.name;
    best = std::min(best, r.s.rmse);
  }
  EXPECT_LE(best, 1.3 * kf_clean);
  EXPECT_GE(kf_dirty, 2.0 * best);
}

// ---- chi-square gate ------------------------------------------------------------------
TEST(ChiSquareGate, TestRatioIsInnovationSquaredOverGateSquaredTimesS) {
  const Kf kf{kModel};
  auto b = some_prior();
  ChiSquareGate gate(0.9973);
  const Vec<2> z{2.0, -1.0};
  const auto report = kf.update(b, kH, z, Mat<2, 2>::Identity(), gate);
  EXPECT_NEAR(report.test_ratio, report.nis / chi_square_quantile(0.9973, 2.0), 1e-12);

  // In one dimension the ratio is ν² / (gate² S) with the gate in σ: 0.9973 is 3.0σ to 4 digits.
  Mat<1, 1> S{4.0}, r{1.0};
  Vec<1> nu{5.0};
  const Decision d = gate(Innovation<1>{nu, S, r, 25.0 / 5.0, 0}, r);
  EXPECT_NEAR(d.test_ratio, 25.0 / (9.0 * 5.0), 1e-3);
  EXPECT_TRUE(d.accept);
}

// A true 30 m step in the target's position (at 1 m noise, 30σ): the gate rejects it, then
// opens after `lockout_after` = 10 rejections, and the estimate is back within 3σ (filter
// σ + 3 m of measurement noise) of the new level for good 28 steps after the jump (this
// seed; the open gate needs ~18 updates to pull 30 m in with the CV gain). Without the
// lock-out mechanism it never recovers.
TEST(ChiSquareGate, RecoversFromLockOutAfterATrueStep) {
  const Kf kf{kModel};
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  std::mt19937_64 g(3);
  auto run = [&](GateOptions options) {
    ChiSquareGate gate(options);
    Gaussian<Vec<4>> b{Vec<4>::Zero(), Mat<4, 4>::Identity()};
    Vec<4> x = Vec<4>::Zero();
    int recovered_at = -1;
    for (int k = 0; k < 100; ++k) {
      if (k == 50) x(0) += 30.0;  // the genuine jump
      x = kModel(x, 0.1);
      const Vec<2> z = test::sample<2>(x.head<2>(), R, g);
      EXPECT_EQ(kf.predict(b, 0.1), Status::Accepted);
      const Status fused = kf.update(b, kH, z, R, gate).status;
      EXPECT_TRUE(fused == Status::Accepted || fused == Status::GatedOut);
      const bool within = std::abs(b.mean(0) - x(0)) < 3.0 * std::sqrt(b.cov(0, 0)) + 3.0;
      if (k > 50 && within && recovered_at < 0) recovered_at = k - 50;
      if (k > 50 && !within) recovered_at = -1;
    }
    return recovered_at;
  };
  const int with_recovery = run({});
  EXPECT_GE(with_recovery, 10);  // the first 10 innovations after the jump are rejected
  EXPECT_LE(with_recovery, 30);
  std::printf("gated KF back within 3 sigma %d steps after the jump\n", with_recovery);
  EXPECT_EQ(run({.lockout_after = 0}), -1);
}

// ---- Huber ----------------------------------------------------------------------------
// The IRLS fixed point is the minimiser of ½‖x − x̄‖²_P⁻¹ + Σ ρ_k(eᵢ): its gradient
// P⁻¹(x − x̄) − Hᵀ L⁻ᵀ ψ_k(e) vanishes at the posterior mean (to the IRLS tolerance).
TEST(HuberWeighting, PosteriorMinimisesTheHuberCost) {
  const Kf kf{kModel};
  const Gaussian<Vec<4>> prior = some_prior();
  const Mat<2, 2> R{{2.0, 0.3}, {0.3, 1.0}};
  const Mat<2, 2> L = R.llt().matrixL();
  const Mat<2, 4> H = kH.H();
  for (const Vec<2>& z : {Vec<2>{1.5, -1.0}, Vec<2>{25.0, -2.0}, Vec<2>{-30.0, 40.0}}) {
    auto b = prior;
    const auto report = kf.update(b, kH, z, R, HuberWeighting({.max_iterations = 100, .tolerance = 1e-12}));
    ASSERT_EQ(report.status, Status::Accepted);
    const Vec<2> e = L.triangularView<Eigen::Lower>().solve(z - H * b.mean);
    const Vec<2> psi = e.array().max(-1.345).min(1.345);
    const Vec<4> gradient = prior.cov.llt().solve(b.mean - prior.mean) -
                            H.transpose() * L.transpose().triangularView<Eigen::Upper>().solve(psi);
    EXPECT_LT(gradient.norm(), 1e-8) << "z = " << z.transpose();
    EXPECT_TRUE(test::IsSymmetricPsd(b.cov));
  }
}

TEST(HuberWeighting, InliersGetTheStandardUpdate) {
  const Kf kf{kModel};
  auto a = some_prior(), b = some_prior();
  const Vec<2> z{1.2, -1.7};  // posterior residuals well inside k = 1.345σ
  ASSERT_EQ(kf.update(a, kH, z, Mat<2, 2>::Identity()).status, Status::Accepted);
  const auto report = kf.update(b, kH, z, Mat<2, 2>::Identity(), HuberWeighting{});
  EXPECT_DOUBLE_EQ(report.weight, 1.0);
  EXPECT_LT(test::max_abs_diff(a.mean, b.mean), 1e-15);
  EXPECT_LT(test::max_abs_diff(a.cov, b.cov), 1e-15);
}

// ---- Student-t --------------------------------------------------------------------------
TEST(StudentTWeighting, InfiniteDegreesOfFreedomIsTheGaussianUpdate) {
  const Ukf ukf{kModel};
  auto a = some_prior(), b = some_prior();
  const Vec<2> z{8.0, -5.0};
  ASSERT_EQ(ukf.update(a, kH, z, Mat<2, 2>::Identity()).status, Status::Accepted);
  ASSERT_EQ(ukf.update(b, kH, z, Mat<2, 2>::Identity(), StudentTWeighting({.dof = 1e12})).status,
            Status::Accepted);
  EXPECT_LT(test::max_abs_diff(a.mean, b.mean), 1e-9);  // E[λ] = 1 + O(1/ν)
  EXPECT_LT(test::max_abs_diff(a.cov, b.cov), 1e-9);
}

// At convergence E[λ] satisfies its own VB equation with the posterior it produced.
TEST(StudentTWeighting, WeightIsTheVariationalFixedPoint) {
  const Kf kf{kModel};
  auto b = some_prior();
  const Gaussian<Vec<4>> prior = b;
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  const Vec<2> z{30.0, 0.0};
  const auto report =
      kf.update(b, kH, z, R, StudentTWeighting({.dof = 4.0, .max_iterations = 200, .tolerance = 1e-14}));
  const double lambda = report.weight;
  const Mat<2, 4> H = kH.H();
  const Vec<2> r = z - H * b.mean;
  const Mat<2, 2> Pzz_post = H * b.cov * H.transpose();
  EXPECT_LT(lambda, 0.1);  // a 30σ outlier is heavily down-weighted
  EXPECT_NEAR(lambda, (4.0 + 2.0) / (4.0 + r.squaredNorm() + Pzz_post.trace()), 1e-10);
  EXPECT_LT(std::abs(b.mean(0) - prior.mean(0)), 1.0);
}

// ---- Hajiyev–Soken fault scaling ------------------------------------------------------
TEST(FaultNoiseScaling, ScalesRByTheSingleFactorOnlyAboveTheThreshold) {
  const Kf kf{kModel};
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  auto a = some_prior(), b = some_prior();
  ASSERT_EQ(kf.update(a, kH, Vec<2>{1.0, -2.0}, R).status, Status::Accepted);
  ASSERT_EQ(kf.update(b, kH, Vec<2>{1.0, -2.0}, R, FaultNoiseScaling{}).status, Status::Accepted);
  EXPECT_LT(test::max_abs_diff(a.mean, b.mean), 1e-15);

  auto c = some_prior();
  const Vec<2> z{40.0, 10.0};
  const Vec<2> nu = z - c.mean.head<2>();
  const Mat<2, 2> Pzz = c.cov.topLeftCorner<2, 2>();
  const double s = (nu.squaredNorm() - Pzz.trace()) / R.trace();
  auto d = c;
  const auto report = kf.update(c, kH, z, R, FaultNoiseScaling{});
  ASSERT_EQ(kf.update(d, kH, z, Mat<2, 2>(s * R)).status, Status::Accepted);
  EXPECT_GT(report.test_ratio, 1.0);
  EXPECT_NEAR(report.weight, 1.0 / s, 1e-12);
  EXPECT_LT(test::max_abs_diff(c.mean, d.mean), 1e-12);
  EXPECT_LT(test::max_abs_diff(c.cov, d.cov), 1e-12);
}

// ---- the same policy on every filter: the square-root UKF and the iterated EKF ---------
// A policy sees only the moments, so on a linear model the SR-UKF with a policy equals the
// UKF with it, and the IEKF (iterating, the policy re-run per linearisation) equals the KF.
TEST(RobustPolicies, EveryPolicyServesTheSquareRootUkfAndTheIteratedEkf) {
  const Kf kf{kModel};
  const Ukf ukf{kModel};
  const SrUkf srukf{kModel};
  const Ekf iekf{kModel, EkfOptions{.iterations = 3}};
  const Mat<2, 2> R{{1.0, 0.2}, {0.2, 0.5}};
  const Vec<2> z{12.0, -9.0};  // an outlier: every policy acts on it
  auto check = [&](auto make_policy, const char* name) {
    auto a = some_prior(), c = some_prior(), d = some_prior();
    SqrtGaussian<Vec<4>> b{a.mean, Mat<4, 4>(a.cov.llt().matrixL())};
    auto pa = make_policy(), pb = make_policy(), pc = make_policy(), pd = make_policy();
    ASSERT_EQ(ukf.update(a, kH, z, R, pa).status, Status::Accepted);
    ASSERT_EQ(srukf.update(b, kH, z, R, pb).status, Status::Accepted);
    ASSERT_EQ(kf.update(c, kH, z, R, pc).status, Status::Accepted);
    ASSERT_EQ(iekf.update(d, kH, z, R, pd).status, Status::Accepted);
    EXPECT_LT(test::max_abs_diff(a.mean, b.mean), 1e-9) << name;  // sigma-point round-off
    EXPECT_LT(test::max_abs_diff(a.cov, b.covariance()), 1e-9) << name;
    EXPECT_LT(test::max_abs_diff(c.mean, d.mean), 1e-12) << name;
    EXPECT_LT(test::max_abs_diff(c.cov, d.cov), 1e-12) << name;
    EXPECT_LT(test::max_abs_diff(a.mean, c.mean), 1e-9) << name;
  };
  check([] { return HuberWeighting{}; }, "Huber");
  check([] { return StudentTWeighting{}; }, "Student-t");
  check([] { return FaultNoiseScaling{}; }, "Hajiyev-Soken");
  check([] { return SageHusaNoise<2>{}; }, "Sage-Husa");
  check([] { return VbAdaptiveNoise<2>{}; }, "VB");
  check([] { return RobustAdaptive<SageHusaNoise<2>, HuberWeighting>{}; }, "Huber-SageHusa");
}

// ---- invalid input: every policy leaves belief and policy untouched -------------------
TEST(RobustPolicies, InvalidInputLeavesTheBeliefBitIdentical) {
  const Ekf ekf{kModel};
  const Vec<2> bad{std::numeric_limits<double>::quiet_NaN(), 0.0};
  auto check = [&](auto policy) {
    auto b = some_prior();
    const auto before = b;
    const auto report = ekf.update(b, kH, bad, Mat<2, 2>::Identity(), policy);
    EXPECT_EQ(report.status, Status::InvalidInput);
    EXPECT_EQ(b.mean, before.mean);
    EXPECT_EQ(b.cov, before.cov);
  };
  check(ChiSquareGate{});
  check(HuberWeighting{});
  check(StudentTWeighting{});
  check(FaultNoiseScaling{});
}

}  // namespace test_robust_policies
}  // namespace uavkf
