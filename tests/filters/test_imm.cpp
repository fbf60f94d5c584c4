// The interacting multiple model estimator (filters/imm.hpp): with one mode it is its filter;
// its mode probabilities follow a known switch of sensor noise and a manoeuvre; it runs over
// the EKF and the UKF; and it keeps its invariants (probabilities normalised and above the
// floor, symmetric PSD covariances, bad input leaving the belief bit-identical).
// Measured figures are recorded as test properties (--gtest_output=xml shows them).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_imm {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDt = 0.1;  // s

using CV = ConstantVelocity<2>;
using Pos = PositionMeasurement<2>;
const Mat<2, 2> kR = 0.25 * Mat<2, 2>::Identity();  // σ = 0.5 m per axis

// Π with probability `stay` of keeping the mode per step (mean sojourn 1 / (1 − stay) steps).
Mat<2, 2> sticky(double stay) {
  Mat<2, 2> T;
  T << stay, 1.0 - stay, 1.0 - stay, stay;
  return T;
}

template <class Belief>
void expect_identical(const Belief& a, const Belief& b) {
  for (std::size_t j = 0; j < a.modes.size(); ++j) {
    EXPECT_EQ(a.modes[j].mean, b.modes[j].mean) << "mode " << j;
    EXPECT_EQ(a.modes[j].cov, b.modes[j].cov) << "mode " << j;
  }
  EXPECT_EQ(a.probabilities, b.probabilities);
}

// Rejects when the NIS exceeds a threshold; stateless, so one object may serve every mode.
struct NisGate {
  double threshold;
  template <int M>
  Decision operator()(const Innovation<M>& in, Mat<M, M>&) const {
    if (in.nis > threshold) return {false, 0.0};
    return {};
  }
};

// ---------------------------------------------------------------------------------------------
// 1. Reduction to the base filter.

// Identical modes make every mixture a single Gaussian: mixing returns each mode's belief and
// the combination their common one, whatever Π and μ. The only extra arithmetic is weights
// summing to 1 within a few ulps, so 1e-12 on means and covariances of order 1-10 leaves
// hundreds of ulps of headroom over 100 steps.
template <class ImmT>
void expect_equals_kf(const ImmT& imm, const typename ImmT::Probabilities& probabilities) {
  const Kf<CV>& kf = imm.mode_filters()[0];
  Gaussian<Vec<4>> reference{Vec<4>(1.0, -2.0, 0.5, 0.3), test::random_spd<4>(4, 2.0)};
  auto b = imm.initial_belief(reference, probabilities);
  std::mt19937_64 g(11);
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(imm.predict(b, kDt), Status::Accepted);
    ASSERT_EQ(kf.predict(reference, kDt), Status::Accepted);
    const Vec<2> z = reference.mean.head<2>() + 0.5 * test::randn<2>(2, g);
    ASSERT_EQ(imm.update(b, Pos{}, z, kR).status, Status::Accepted);
    ASSERT_EQ(kf.update(reference, Pos{}, z, kR).status, Status::Accepted);
    const Gaussian<Vec<4>> combined = b.combined();
    ASSERT_LT(test::max_abs_diff(combined.mean, reference.mean), 1e-12) << "step " << k;
    ASSERT_LT(test::max_abs_diff(combined.cov, reference.cov), 1e-12) << "step " << k;
  }
}

TEST(Imm, OneModeEqualsItsKalmanFilter) {
  const Imm imm{std::array{Kf{CV{.q = 0.5}}}, Mat<1, 1>::Identity()};
  expect_equals_kf(imm, Vec<1>(1.0));
}

TEST(Imm, IdenticalModesEqualTheirKalmanFilterForAnyTransitionMatrix) {
  const Kf kf{CV{.q = 0.5}};
  Mat<3, 3> transition;
  transition << 0.7, 0.2, 0.1,  //
      0.3, 0.3, 0.4,            //
      0.0, 0.5, 0.5;
  const Imm imm{std::array{kf, kf, kf}, transition};
  expect_equals_kf(imm, Vec<3>(0.2, 0.5, 0.3));
}

// With dt = 0 the KF's prediction is the identity (F = I, Q = 0), so predict() exposes the
// mixing step: c̄_j = Σ_i Π_ij μ_i, μ_i|j = Π_ij μ_i / c̄_j, x0_j = Σ_i μ_i|j x_i,
// P0_j = Σ_i μ_i|j (P_i + (x_i − x0_j)(x_i − x0_j)ᵀ). Means and covariances of order 1 to
// 1e-12 (rounding); probabilities to 1e-8, the floor's mixing moving them by K·floor = 2e-9.
TEST(Imm, ZeroStepPredictIsTheMixingStep) {
  const Imm imm{std::array{Kf{CV{}}, Kf{CV{}}}, sticky(0.9)};
  ImmBelief<Vec<4>, 2> b;
  b.modes = {Gaussian<Vec<4>>{Vec<4>(0.0, 0.0, 1.0, 0.0), Mat<4, 4>::Identity()},
             Gaussian<Vec<4>>{Vec<4>(2.0, 1.0, 0.0, 1.0), 2.0 * Mat<4, 4>::Identity()}};
  b.probabilities = Vec<2>(0.7, 0.3);
  const auto before = b;
  ASSERT_EQ(imm.predict(b, 0.0), Status::Accepted);
  const Vec<2> predicted(0.7 * 0.9 + 0.3 * 0.1, 0.7 * 0.1 + 0.3 * 0.9);
  EXPECT_LT(test::max_abs_diff(b.probabilities, predicted), 1e-8);
  for (int j = 0; j < 2; ++j) {
    const Vec<2> mixing = sticky(0.9).col(j).cwiseProduct(before.probabilities) / predicted(j);
    const Vec<4> x0 = mixing(0) * before.modes[0].mean + mixing(1) * before.modes[1].mean;
    Mat<4, 4> P0 = Mat<4, 4>::Zero();
    for (int i = 0; i < 2; ++i) {
      const Vec<4> d = before.modes[i].mean - x0;
      P0 += mixing(i) * (before.modes[i].cov + d * d.transpose());
    }
    EXPECT_LT(test::max_abs_diff(b.modes[j].mean, x0), 1e-12) << "mode " << j;
    EXPECT_LT(test::max_abs_diff(b.modes[j].cov, P0), 1e-12) << "mode " << j;
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Mode probabilities follow a known switch.

constexpr int kRuns = 5;
constexpr int kSteps = 200;
constexpr int kSwitch = 100;  // first step of the second regime

// Runs `imm` over kRuns seeded scenarios; `truth_step(x, k, g)` advances the truth and
// `noise(k)` is the R measurements are drawn with at step k. Returns, per step, μ_j of mode
// `watched` averaged over the runs, and checks that every step is accepted.
template <class ImmT, class TruthStep, class Noise, class RPerMode>
std::vector<double> average_probability(const ImmT& imm, const RPerMode& R_per_mode, TruthStep&& truth_step,
                                        Noise&& noise, int watched) {
  std::vector<double> average(kSteps, 0.0);
  std::mt19937_64 g(2024);
  for (int run = 0; run < kRuns; ++run) {
    Vec<4> x(0.0, 0.0, 10.0, 0.0);
    auto b =
        imm.initial_belief({x, Vec<4>(1.0, 1.0, 1.0, 1.0).asDiagonal()}, ImmT::Probabilities::Constant(0.5));
    for (int k = 0; k < kSteps; ++k) {
      x = truth_step(x, k, g);
      const Vec<2> z = test::sample<2>(Pos{}(x), noise(k), g);
      EXPECT_EQ(imm.predict(b, kDt), Status::Accepted);
      EXPECT_EQ(imm.update(b, Pos{}, z, R_per_mode).status, Status::Accepted);
      average[k] += b.probabilities(watched) / kRuns;
    }
  }
  return average;
}

double mean_over(const std::vector<double>& v, int begin, int end) {
  double s = 0.0;
  for (int k = begin; k < end; ++k) s += v[k];
  return s / (end - begin);
}

// Steps from `from`, counted from 1, to the first v[k] above `level` (v.size() − from + 1 if none).
int steps_to_exceed(const std::vector<double>& v, int from, double level) {
  int k = from;
  while (k < static_cast<int>(v.size()) && v[k] <= level) ++k;
  return k - from + 1;
}

// GIVEN a 2-D constant-velocity target (q = 0.1 m²/s³) observed in position every 0.1 s, and
// an IMM of two Kalman filters with the same motion model that assume the nominal R (σ = 0.5 m)
// or a degraded 25 R (σ = 2.5 m), staying in a mode with probability 0.95 per step,
// WHEN the sensor degrades from R to 25 R at step 100 of 200,
// THEN the degraded mode's probability averages below 0.1 before the switch and the average
// over 5 seeded runs exceeds 0.9 within 3 steps after it and stays above 0.9 on average.
// Margin: a 25-fold variance ratio gives ~20 nats of evidence per 2-D measurement, against
// log(0.95 / 0.05) ≈ 3 of prior, so one or two measurements decide.
TEST(Imm, DegradedSensorModeTakesOverWithinThreeStepsOfTheSwitch) {
  const CV cv{.q = 0.1};
  const Imm imm{std::array{Kf{cv}, Kf{cv}}, sticky(0.95)};
  const std::array<Mat<2, 2>, 2> R_per_mode{kR, 25.0 * kR};
  const auto mu_degraded = average_probability(
      imm, R_per_mode,
      [&cv](const Vec<4>& x, int, std::mt19937_64& g) { return test::sample<4>(cv(x, kDt), cv.Q(kDt), g); },
      [](int k) { return k < kSwitch ? kR : Mat<2, 2>(25.0 * kR); }, 1);

  const double before = mean_over(mu_degraded, 0, kSwitch);
  const int steps = steps_to_exceed(mu_degraded, kSwitch, 0.9);
  const double after = mean_over(mu_degraded, kSwitch + steps, kSteps);
  RecordProperty("mean_mu_degraded_before_switch", std::to_string(before));
  RecordProperty("steps_to_exceed_0.9", steps);
  RecordProperty("mean_mu_degraded_after_crossing", std::to_string(after));
  EXPECT_LT(before, 0.1);
  EXPECT_LE(steps, 3);
  EXPECT_GT(after, 0.9);
}

// GIVEN a target flying straight at 10 m/s, observed in position (σ = 0.5 m) every 0.1 s, and
// an IMM of a cruise mode (q = 0.01 m²/s³) and a manoeuvre mode (q = 10 m²/s³) that stays in
// a mode with probability 0.99 per step,
// WHEN it pulls 10 m/s² sideways for 3 s (steps 100-129) and then flies straight again,
// THEN the manoeuvre mode's probability averages below 0.15 while cruising, above 0.8 over the
// pull (after its first 5 steps) and below 0.2 from 3 s after the pull on, over 5 seeded runs.
// Straight flight separates the modes only through the size of S, so the cruise figure is
// the weak one: 0.05 here, at most 0.065 with six other seeds.
TEST(Imm, ManoeuvreModeRisesDuringAPullAndFallsAfterIt) {
  constexpr int kPullBegin = kSwitch, kPullEnd = kSwitch + 30;
  const Imm imm{std::array{Kf{CV{.q = 0.01}}, Kf{CV{.q = 10.0}}}, sticky(0.99)};
  const auto mu_manoeuvre = average_probability(
      imm, std::array<Mat<2, 2>, 2>{kR, kR},
      [](const Vec<4>& x, int k, std::mt19937_64&) {
        const Vec<2> a = (k >= kPullBegin && k < kPullEnd) ? Vec<2>(0.0, 10.0) : Vec<2>::Zero();
        Vec<4> y;
        y << x.head<2>() + kDt * x.tail<2>() + 0.5 * kDt * kDt * a, x.tail<2>() + kDt * a;
        return y;
      },
      [](int) { return kR; }, 1);

  const double cruise = mean_over(mu_manoeuvre, 20, kPullBegin);
  const double pull = mean_over(mu_manoeuvre, kPullBegin + 5, kPullEnd);
  const double after = mean_over(mu_manoeuvre, kPullEnd + 30, kSteps);
  RecordProperty("mean_mu_manoeuvre_cruise", std::to_string(cruise));
  RecordProperty("mean_mu_manoeuvre_pull", std::to_string(pull));
  RecordProperty("mean_mu_manoeuvre_after", std::to_string(after));
  EXPECT_LT(cruise, 0.15);
  EXPECT_GT(pull, 0.8);
  EXPECT_LT(after, 0.2);
}

// ---------------------------------------------------------------------------------------------
// 3. Nonlinear mode filters.

// A target ~100 m from the sensor (as in test_consistency.cpp: 1 m range, 0.5° bearing noise)
// on a constant-velocity track with q = 0.1 m²/s³, tracked by a low-q / high-q IMM for 100
// steps of 0.5 s. Range noise alone puts a raw fix ~1.3 m off; the filtered position error is
// required below 1.5 m RMS over the last 50 steps and its NEES below the 0.999 chi-square(2)
// quantile at the end.
template <class Filter>
void expect_tracks_range_bearing(const Filter& low, const Filter& high) {
  const CV truth_model{.q = 0.1};
  const RangeBearing h;
  const double bearing_sigma = 0.5 * std::numbers::pi / 180.0;
  const Mat<2, 2> R = Vec<2>(1.0, bearing_sigma * bearing_sigma).asDiagonal();
  const Imm imm{std::array{low, high}, sticky(0.95)};
  std::mt19937_64 g(5);
  Vec<4> x(80.0, 60.0, -1.0, 0.5);
  auto b = imm.initial_belief({x, Vec<4>(1.0, 1.0, 0.25, 0.25).asDiagonal()}, Vec<2>(0.5, 0.5));
  double squared_error = 0.0;
  for (int k = 0; k < 100; ++k) {
    x = test::sample<4>(truth_model(x, 0.5), truth_model.Q(0.5), g);
    ASSERT_EQ(imm.predict(b, 0.5), Status::Accepted);
    ASSERT_EQ(imm.update(b, h, test::sample<2>(h(x), R, g), R).status, Status::Accepted);
    const Vec<4> error = b.combined().mean - x;
    if (k >= 50) squared_error += error.head<2>().squaredNorm() / 50;
  }
  const Gaussian<Vec<4>> estimate = b.combined();
  const Vec<2> e = (x - estimate.mean).head<2>();
  ::testing::Test::RecordProperty("rms_position_error_m", std::to_string(std::sqrt(squared_error)));
  EXPECT_LT(std::sqrt(squared_error), 1.5);
  const Mat<2, 2> P_position = estimate.cov.topLeftCorner<2, 2>();
  EXPECT_LT(e.dot(P_position.llt().solve(e)), chi_square_quantile(0.999, 2));
  EXPECT_TRUE(test::IsSymmetricPsd(estimate.cov));
}

TEST(Imm, TracksRangeBearingWithEkfModes) {
  expect_tracks_range_bearing(Ekf{CV{.q = 0.01}}, Ekf{CV{.q = 1.0}});
}

TEST(Imm, TracksRangeBearingWithUkfModes) {
  expect_tracks_range_bearing(Ukf{CV{.q = 0.01}}, Ukf{CV{.q = 1.0}});
}

// ---------------------------------------------------------------------------------------------
// 4. Invariants, gating, failures and bad input.

// Π = I gives no prior way back, so the nominal-sensor phase drives the degraded mode to the
// floor; it must still come back within 3 steps of the switch, from the floor alone.
TEST(Imm, ProbabilitiesStayNormalisedAboveTheFloorAndModesComeBack) {
  const CV cv{.q = 0.1};
  const Imm imm{std::array{Kf{cv}, Kf{cv}}, Mat<2, 2>::Identity()};
  const double floor = imm.options().probability_floor;
  const std::array<Mat<2, 2>, 2> R_per_mode{kR, 25.0 * kR};
  std::mt19937_64 g(8);
  Vec<4> x(0.0, 0.0, 10.0, 0.0);
  auto b = imm.initial_belief({x, Mat<4, 4>::Identity()}, Vec<2>(0.5, 0.5));
  double lowest = 1.0;
  int back_at = -1;
  for (int k = 0; k < kSteps; ++k) {
    x = test::sample<4>(cv(x, kDt), cv.Q(kDt), g);
    const Vec<2> z = test::sample<2>(Pos{}(x), k < kSwitch ? kR : Mat<2, 2>(25.0 * kR), g);
    ASSERT_EQ(imm.predict(b, kDt), Status::Accepted);
    ASSERT_EQ(imm.update(b, Pos{}, z, R_per_mode).status, Status::Accepted);
    ASSERT_GE(b.probabilities.minCoeff(), floor) << "step " << k;
    ASSERT_NEAR(b.probabilities.sum(), 1.0, 1e-12) << "step " << k;  // a few ulps
    ASSERT_TRUE(test::IsSymmetricPsd(b.combined().cov)) << "step " << k;
    for (const auto& mode : b.modes) ASSERT_TRUE(test::IsSymmetricPsd(mode.cov)) << "step " << k;
    lowest = std::min(lowest, b.probabilities(1));
    if (k >= kSwitch && back_at < 0 && b.probabilities(1) > 0.9) back_at = k - kSwitch + 1;
  }
  RecordProperty("steps_back_above_0.9_from_floor", back_at);
  EXPECT_LT(lowest, 10.0 * floor);  // the floor was reached, so the come-back is from it
  EXPECT_GE(back_at, 1);
  EXPECT_LE(back_at, 3);
}

TEST(Imm, GatedModeKeepsItsPriorAndIsWeighedByItsLikelihood) {
  const Imm imm{std::array{Kf{CV{}}, Kf{CV{}}}, sticky(0.9)};
  auto b = imm.initial_belief({Vec<4>::Zero(), 0.01 * Mat<4, 4>::Identity()}, Vec<2>(0.6, 0.4));
  const auto before = b;
  // NIS = 2 · 3² / (0.01 + 0.25) ≈ 69 in mode 0 (R), 2 · 3² / (0.01 + 6.25) ≈ 2.9 in mode 1
  // (25 R): with a gate at 10 only mode 0 gates.
  const Vec<2> z(3.0, 3.0);
  const std::array<Mat<2, 2>, 2> R_per_mode{kR, 25.0 * kR};
  const auto report = imm.update(b, Pos{}, z, R_per_mode, std::array{NisGate{10.0}, NisGate{10.0}});
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_EQ(report.modes[0].status, Status::GatedOut);
  EXPECT_EQ(report.modes[1].status, Status::Accepted);
  EXPECT_EQ(b.modes[0].mean, before.modes[0].mean);
  EXPECT_EQ(b.modes[0].cov, before.modes[0].cov);
  // μ_j ∝ μ_j N(z; 0, S_j), S_j = 0.01 I + R_j, before the floor (1e-9 · K relative).
  double w[2];
  for (int j = 0; j < 2; ++j) {
    const Mat<2, 2> S = 0.01 * Mat<2, 2>::Identity() + R_per_mode[j];
    w[j] = before.probabilities(j) * std::exp(-0.5 * z.dot(S.llt().solve(z))) /
           (2.0 * std::numbers::pi * std::sqrt(S.determinant()));
    EXPECT_NEAR(report.log_likelihood(j), std::log(w[j] / before.probabilities(j)), 1e-12);
  }
  EXPECT_NEAR(b.probabilities(0), w[0] / (w[0] + w[1]), 1e-8);

  // Gated in every mode: the measurement is an outlier for the IMM, which stays as it was.
  const auto gated = b;
  EXPECT_EQ(imm.update(b, Pos{}, Vec<2>(30.0, 30.0), R_per_mode, NisGate{10.0}).status, Status::GatedOut);
  expect_identical(b, gated);
}

TEST(Imm, NumericallyFailedModeKeepsItsPriorAndItsProbability) {
  const Imm imm{std::array{Kf{CV{}}, Kf{CV{}}}, sticky(0.9)};
  auto b = imm.initial_belief({Vec<4>::Zero(), Mat<4, 4>::Identity()}, Vec<2>(0.7, 0.3));
  ASSERT_EQ(imm.predict(b, kDt), Status::Accepted);
  const auto before = b;
  Mat<2, 2> not_pd = kR;
  not_pd(0, 0) = -100.0;  // S = HPHᵀ + R indefinite in mode 1
  const auto report = imm.update(b, Pos{}, Vec<2>(0.3, -0.2), std::array{kR, not_pd});
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_EQ(report.modes[1].status, Status::NumericalFailure);
  EXPECT_EQ(b.modes[1].mean, before.modes[1].mean);
  EXPECT_EQ(b.modes[1].cov, before.modes[1].cov);
  EXPECT_NE(b.modes[0].mean, before.modes[0].mean);
  // Neutral likelihood, here mode 0's (the only informed one): μ_1 unchanged up to the
  // floor's mixing, |Δμ| <= K · floor = 2e-9.
  EXPECT_DOUBLE_EQ(report.log_likelihood(1), report.log_likelihood(0));
  EXPECT_NEAR(b.probabilities(1), before.probabilities(1), 2e-9);

  // Failed in every mode: NumericalFailure, belief unchanged.
  const auto failed = b;
  EXPECT_EQ(imm.update(b, Pos{}, Vec<2>(0.3, -0.2), not_pd).status, Status::NumericalFailure);
  expect_identical(b, failed);
}

TEST(Imm, BadInputLeavesTheBeliefBitIdentical) {
  const Imm imm{std::array{Kf{CV{.q = 0.1}}, Kf{CV{.q = 10.0}}}, sticky(0.95)};
  auto b = imm.initial_belief({Vec<4>(1.0, 2.0, 0.5, -0.5), Mat<4, 4>::Identity()}, Vec<2>(0.5, 0.5));
  ASSERT_EQ(imm.predict(b, kDt), Status::Accepted);
  ASSERT_EQ(imm.update(b, Pos{}, Vec<2>(1.1, 2.0), kR).status, Status::Accepted);
  const auto original = b;

  for (double bad : {kNaN, kInf, -kInf}) {
    EXPECT_EQ(imm.update(b, Pos{}, Vec<2>(1.0, bad), kR).status, Status::InvalidInput);
    Mat<2, 2> R_bad = kR;
    R_bad(0, 1) = R_bad(1, 0) = bad;
    // The bad R is mode 1's: mode 0 must not have been updated either.
    EXPECT_EQ(imm.update(b, Pos{}, Vec<2>(1.0, 2.0), std::array{kR, R_bad}).status, Status::InvalidInput);
    EXPECT_EQ(imm.predict(b, bad), Status::InvalidInput);
    expect_identical(b, original);
  }
  EXPECT_EQ(imm.predict(b, -0.1), Status::InvalidInput);
  expect_identical(b, original);

  // Wrong sizes need a Dynamic-size measurement model.
  const LinearObservation<Dynamic, 4> h_dynamic{Pos{}.H()};
  EXPECT_EQ(imm.update(b, h_dynamic, VecX::Zero(3), MatX::Identity(3, 3)).status, Status::InvalidInput);
  EXPECT_EQ(imm.update(b, h_dynamic, VecX::Zero(2), MatX::Identity(3, 3)).status, Status::InvalidInput);
  expect_identical(b, original);
  ASSERT_EQ(imm.update(b, h_dynamic, VecX(Vec<2>(1.0, 2.0)), MatX(kR)).status, Status::Accepted);

  // Probabilities that are not a distribution above the floor are rejected, as is a corrupt mode.
  auto bad_probabilities = original;
  bad_probabilities.probabilities = Vec<2>(0.7, 0.7);
  const auto kept = bad_probabilities;
  EXPECT_EQ(imm.predict(bad_probabilities, kDt), Status::InvalidInput);
  EXPECT_EQ(imm.update(bad_probabilities, Pos{}, Vec<2>(1.0, 2.0), kR).status, Status::InvalidInput);
  expect_identical(bad_probabilities, kept);
  auto corrupt = original;
  corrupt.modes[1].cov(2, 2) = kNaN;
  EXPECT_EQ(imm.predict(corrupt, kDt), Status::InvalidInput);
  EXPECT_EQ(imm.update(corrupt, Pos{}, Vec<2>(1.0, 2.0), kR).status, Status::InvalidInput);
  EXPECT_EQ(corrupt.modes[0].mean, original.modes[0].mean);
  EXPECT_EQ(corrupt.modes[0].cov, original.modes[0].cov);
  EXPECT_TRUE(std::isnan(corrupt.modes[1].cov(2, 2)));
}

TEST(Imm, ConstructionRejectsAnInvalidTransitionMatrixOrFloor) {
  const std::array modes{Kf{CV{}}, Kf{CV{}}};
  Mat<2, 2> row_sum;
  row_sum << 0.9, 0.2, 0.1, 0.9;
  Mat<2, 2> negative;
  negative << 1.1, -0.1, 0.1, 0.9;
  Mat<2, 2> unreachable;
  unreachable << 1.0, 0.0, 1.0, 0.0;  // no way into mode 1
  Mat<2, 2> not_finite = sticky(0.9);
  not_finite(0, 0) = kNaN;
  for (const Mat<2, 2>& T : {row_sum, negative, unreachable, not_finite})
    EXPECT_THROW((Imm{modes, T}), std::invalid_argument) << T;
  EXPECT_THROW((Imm{modes, sticky(0.9), ImmOptions{.probability_floor = 0.0}}), std::invalid_argument);
  EXPECT_THROW((Imm{modes, sticky(0.9), ImmOptions{.probability_floor = 0.5}}), std::invalid_argument);
  const Imm imm{modes, sticky(0.9)};
  const Gaussian<Vec<4>> prior{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  EXPECT_THROW(imm.initial_belief(prior, Vec<2>(0.5, 0.6)), std::invalid_argument);
  EXPECT_THROW(imm.initial_belief(prior, Vec<2>(1.5, -0.5)), std::invalid_argument);
  EXPECT_NO_THROW(imm.initial_belief(prior, Vec<2>(1.0, 0.0)));  // the floor lifts mode 1
}

// On a manifold the combined mean is the weighted boxminus fixed point: Σ μ_j (x_j ⊟ x̄) = 0
// (1e-12: the iteration stops at a step below 1e-12 and converges linearly with a small
// rate for modes 0.2 rad apart), and P = Σ μ_j (P_j + d_j d_jᵀ) with d_j = x_j ⊟ x̄.
TEST(Imm, CombinedMeanOnQuaternionsIsTheWeightedFixedPoint) {
  using Quat = Eigen::Quaterniond;
  ImmBelief<Quat, 3> b;
  const Mat<3, 3> I = Mat<3, 3>::Identity();
  b.modes = {Gaussian<Quat>{so3::exp<double>(Vec<3>(0.1, 0.0, 0.0)), 0.01 * I},
             Gaussian<Quat>{so3::exp<double>(Vec<3>(0.0, 0.2, 0.0)), 0.02 * I},
             Gaussian<Quat>{so3::exp<double>(Vec<3>(0.0, 0.0, -0.1)), 0.03 * I}};
  b.probabilities = Vec<3>(0.5, 0.3, 0.2);
  const Gaussian<Quat> combined = b.combined();
  EXPECT_NEAR(combined.mean.norm(), 1.0, 1e-12);
  Vec<3> residual = Vec<3>::Zero();
  Mat<3, 3> P = Mat<3, 3>::Zero();
  for (int j = 0; j < 3; ++j) {
    const Vec<3> d = boxminus(b.modes[j].mean, combined.mean);
    residual += b.probabilities(j) * d;
    P += b.probabilities(j) * (b.modes[j].cov + d * d.transpose());
  }
  EXPECT_LT(residual.norm(), 1e-12);
  EXPECT_LT(test::max_abs_diff(combined.cov, P), 1e-12);
  EXPECT_TRUE(test::IsSymmetricPsd(combined.cov));
}

}  // namespace test_imm
}  // namespace uavkf
