// Soaks: every filter with every correction policy stepped for a long run of one
// constant-velocity track (2-D, q = 0.5, dt = 0.1 s, position fixes with R = I m²), the truth
// drawn from the filter's own model. Steps: UAVKF_SOAK_STEPS, 20,000 in the suite and 10^7 in
// `make soak` (the Release build). Over the whole run every update is accepted (or gated out
// by the gate), P stays symmetric positive semi-definite (is_symmetric_psd every 1,000 steps
// and at the end) and the NIS mean of each tenth of the run (W steps) keeps to the chi-square
// interval of a W-sample mean (chi2(2W)/W, two-sided 1 - 1e-6: with 10 soaks x 10 windows a
// false failure has probability < 1e-4, and the seed is fixed): no drift of the NIS.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/core.hpp"

namespace uavkf {
namespace test_soak {

using CV = ConstantVelocity<2>;
constexpr double kDt = 0.1;
constexpr int kWindows = 10;
constexpr long kCheckPsdEvery = 1000;

long soak_steps() {
  const char* env = std::getenv("UAVKF_SOAK_STEPS");
  const long n = env ? std::strtol(env, nullptr, 10) : 20'000;
  return n >= kWindows ? n : 20'000;
}

// The truth and its fixes, drawn step by step (10^7 steps are not stored).
class Track {
 public:
  explicit Track(std::uint64_t seed) : rng_(seed) {
    const Mat<4, 4> Q = model_.Q(kDt);
    w_ = Q.llt().matrixL();
  }
  Vec<2> next() {
    x_ = model_.F(kDt) * x_ + w_ * normal4();
    return x_.head<2>() + Vec<2>(noise_(rng_), noise_(rng_));
  }

 private:
  Vec<4> normal4() { return {noise_(rng_), noise_(rng_), noise_(rng_), noise_(rng_)}; }
  CV model_{.q = 0.5};
  Mat<4, 4> w_;
  Vec<4> x_ = Vec<4>::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
};

// What is checked of the NIS: each window's mean against the run's (no drift, for every
// policy: a gate, a re-weighting or an adaptive policy's R̂ moves the NIS mean off 2 by a
// constant) and, for a filter with the true R and no policy, against chi2(2) itself.
enum class Nis { DoesNotDrift, ChiSquare };

template <class Filter, class MakePolicy>
void soak(const Filter& filter, MakePolicy make_policy, const std::string& name, Nis nis = Nis::ChiSquare) {
  const long steps = soak_steps();
  const long window = steps / kWindows;
  const ChiSquareInterval bounds = average_chi_square_interval(1.0 - 1e-6, 2, static_cast<int>(window));
  Track track(7);
  auto belief = typename Filter::Belief{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  auto policy = make_policy();
  const PositionMeasurement<2> h;
  const Mat<2, 2> R = Mat<2, 2>::Identity();
  std::vector<double> window_mean(kWindows, 0.0);
  long gated = 0;
  for (long k = 0; k < window * kWindows; ++k) {
    ASSERT_EQ(filter.predict(belief, kDt), Status::Accepted) << name << " step " << k;
    const auto report = filter.update(belief, h, track.next(), R, policy);
    ASSERT_TRUE(report.status == Status::Accepted || report.status == Status::GatedOut)
        << name << " step " << k << ": " << to_string(report.status);
    gated += report.status == Status::GatedOut;
    window_mean[static_cast<std::size_t>(k / window)] += report.nis / static_cast<double>(window);
    if ((k + 1) % kCheckPsdEvery == 0 || k + 1 == window * kWindows)
      ASSERT_TRUE(is_symmetric_psd(belief.covariance())) << name << " step " << k;
  }
  double run_mean = 0.0;
  for (double m : window_mean) run_mean += m / kWindows;
  double lowest = window_mean.front(), highest = lowest;
  for (std::size_t w = 0; w < window_mean.size(); ++w) {
    lowest = std::min(lowest, window_mean[w]);
    highest = std::max(highest, window_mean[w]);
    EXPECT_GE(window_mean[w] / run_mean, bounds.lower / 2.0) << name << " window " << w;
    EXPECT_LE(window_mean[w] / run_mean, bounds.upper / 2.0) << name << " window " << w;
    if (nis == Nis::ChiSquare) {
      EXPECT_GE(window_mean[w], bounds.lower) << name << " window " << w;
      EXPECT_LE(window_mean[w], bounds.upper) << name << " window " << w;
    }
  }
  std::printf(
      "%-13s %ld steps: NIS mean %.4f, windows %.4f..%.4f (chi2 interval %.4f..%.4f), %ld gated out\n",
      name.c_str(), window * kWindows, run_mean, lowest, highest, bounds.lower, bounds.upper, gated);
}

const CV kModel{.q = 0.5};

TEST(Soak, EveryFilterStaysSymmetricPsdAndItsNisDoesNotDrift) {
  const auto standard = [] { return Standard{}; };
  soak(Kf{kModel}, standard, "KF");
  soak(Ekf{kModel}, standard, "EKF");
  soak(Ukf{kModel}, standard, "UKF");
  soak(SrUkf{kModel}, standard, "SR-UKF");
}

TEST(Soak, EveryPolicyStaysSymmetricPsdAndItsNisDoesNotDrift) {
  const Kf kf{kModel};
  // The gate's NIS mean sits 0.2% above 2 (10^7 steps: 2.0046; a skipped fix leaves the
  // filter slightly off the optimal one), beyond the interval of a 10^6-step window.
  soak(
      kf, [] { return ChiSquareGate{}; }, "KF gate", Nis::DoesNotDrift);
  soak(
      kf, [] { return HuberWeighting{}; }, "Huber-KF", Nis::DoesNotDrift);
  soak(
      kf, [] { return StudentTWeighting{}; }, "Student-t-KF", Nis::DoesNotDrift);
  soak(
      kf, [] { return SageHusaNoise<2>(); }, "SageHusa-KF", Nis::DoesNotDrift);
  soak(
      kf, [] { return VbAdaptiveNoise<2>(); }, "VB-AKF", Nis::DoesNotDrift);
  soak(
      kf, [] { return CovarianceMatchingNoise<2>(); }, "CovMatch-KF", Nis::DoesNotDrift);
}

}  // namespace test_soak
}  // namespace uavkf
