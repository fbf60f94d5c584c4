// Statistical consistency over Monte Carlo runs with fixed seeds (Bar-Shalom, Li & Kirubarajan
// 2001, sec. 5.4.2): at every time step the NEES and NIS averaged over R = 200 independent runs
// is chi-square(R·dof)/R distributed for a consistent filter, so it lies inside the two-sided
// 95% interval at about 95% of the steps. We require at least 90% of the 100 steps inside
// (for a consistent filter the count is Binomial(100, 0.95): 90 is 2.3σ below its mean) and
// the grand average within 10% of its expected value.
#include <numbers>
#include <string>

#include "test_support.hpp"
#include "uavkf/core.hpp"
#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/nees.hpp"

namespace uavkf {
namespace test_consistency {

constexpr int kRuns = 200;
constexpr int kSteps = 100;

struct Consistency {
  eval::MonteCarloAverage nees, nis;
};

// Runs `filter` over kRuns simulated trajectories of (process f, measurement h, noise R).
template <class Filter, class Hm, class Truth>
Consistency monte_carlo(const Filter& filter, const Truth& f, const Hm& h, const Mat<2, 2>& R,
                        const Gaussian<Vec<4>>& prior, double dt) {
  Consistency c;
  std::mt19937_64 g(42);
  for (int run = 0; run < kRuns; ++run) {
    Vec<4> x = test::sample<4>(prior.mean, prior.cov, g);
    Gaussian<Vec<4>> b = prior;
    std::vector<double> nees(kSteps), nis(kSteps);
    for (int k = 0; k < kSteps; ++k) {
      x = test::sample<4>(f(x, dt), f.Q(dt), g);
      const Vec<2> z = test::sample<2>(h(x), R, g);
      EXPECT_EQ(filter.predict(b, dt), Status::Accepted);
      const auto report = filter.update(b, h, z, R);
      EXPECT_EQ(report.status, Status::Accepted);
      nees[k] = eval::nees(x - b.mean, b.cov);
      nis[k] = report.nis;
    }
    c.nees.add_run(nees);
    c.nis.add_run(nis);
  }
  return c;
}

void expect_consistent(const eval::MonteCarloAverage& average, int dof, const std::string& what) {
  const eval::AverageConsistency c = average.check(0.95, dof);
  EXPECT_GE(c.inside, 90) << what << ": steps inside [" << c.interval.lower << ", " << c.interval.upper
                          << "]";
  EXPECT_NEAR(c.mean, dof, 0.1 * dof) << what;
}

void expect_consistent(const Consistency& c, const std::string& filter) {
  expect_consistent(c.nees, 4, filter + " NEES");
  expect_consistent(c.nis, 2, filter + " NIS");
}

TEST(Consistency, ConstantVelocityKfAndUkfNeesAndNisInsideBounds) {
  const ConstantVelocity<2> cv{.q = 0.5};
  const PositionMeasurement<2> h;
  const Mat<2, 2> R = 0.5 * Mat<2, 2>::Identity();
  const Gaussian<Vec<4>> prior{Vec<4>(0, 0, 1, 1), Vec<4>(4, 4, 1, 1).asDiagonal()};
  expect_consistent(monte_carlo(Kf{cv}, cv, h, R, prior, 0.1), "KF");
  expect_consistent(monte_carlo(Ukf{cv}, cv, h, R, prior, 0.1), "UKF");
}

// Nonlinear: a target ~100 m from the sensor, 1 m range and 0.5° bearing noise; the
// linearisation error over the 1σ ellipse is small, so EKF and UKF are both consistent.
TEST(Consistency, RangeBearingEkfAndUkfNeesAndNisInsideBounds) {
  const ConstantVelocity<2> cv{.q = 0.1};
  const RangeBearing h;
  const double bearing_sigma = 0.5 * std::numbers::pi / 180.0;
  const Mat<2, 2> R = Vec<2>(1.0, bearing_sigma * bearing_sigma).asDiagonal();
  const Gaussian<Vec<4>> prior{Vec<4>(80, 60, -1, 0.5), Vec<4>(1, 1, 0.25, 0.25).asDiagonal()};
  expect_consistent(monte_carlo(Ekf{cv}, cv, h, R, prior, 0.5), "EKF");
  expect_consistent(monte_carlo(Ukf{cv}, cv, h, R, prior, 0.5), "UKF");
}

}  // namespace test_consistency
}  // namespace uavkf
