// Scalar random walk x' = x + w, z = x + v: the predicted variance converges to the positive
// root of the algebraic Riccati equation P² − qP − qr = 0, P⁻ = (q + √(q² + 4qr))/2, and the
// filtered variance to P⁻r/(P⁻ + r). Every filter must reach it.
#include <cmath>

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_riccati {

constexpr double q = 0.3, r = 2.0;
const LinearProcess<1> walk{Mat<1, 1>(1.0), Mat<1, 1>(q)};
const LinearObservation<1, 1> direct{Mat<1, 1>(1.0)};

double predicted_steady_state() { return 0.5 * (q + std::sqrt(q * q + 4.0 * q * r)); }

template <class Filter, class Belief>
void expect_riccati(const Filter& f, Belief b) {
  const double p_pred = predicted_steady_state();
  const double p_filt = p_pred * r / (p_pred + r);
  double last_pred = 0.0;
  for (int k = 0; k < 200; ++k) {  // convergence is geometric, ratio r/(P⁻ + r) ≈ 0.65
    ASSERT_EQ(f.predict(b, 1.0), Status::Accepted);
    last_pred = b.covariance()(0, 0);
    ASSERT_EQ(f.update(b, direct, Vec<1>(0.0), Mat<1, 1>(r)).status, Status::Accepted);
  }
  EXPECT_NEAR(last_pred, p_pred, 1e-12 * p_pred);
  EXPECT_NEAR(b.covariance()(0, 0), p_filt, 1e-12 * p_filt);
}

TEST(Riccati, KfReachesClosedFormSteadyState) {
  expect_riccati(Kf{walk}, Gaussian<Vec<1>>{Vec<1>(0.0), Mat<1, 1>(100.0)});
}
TEST(Riccati, EkfReachesClosedFormSteadyState) {
  expect_riccati(Ekf{walk}, Gaussian<Vec<1>>{Vec<1>(0.0), Mat<1, 1>(100.0)});
}
TEST(Riccati, UkfReachesClosedFormSteadyState) {
  expect_riccati(Ukf{walk}, Gaussian<Vec<1>>{Vec<1>(0.0), Mat<1, 1>(100.0)});
}
TEST(Riccati, SrUkfReachesClosedFormSteadyState) {
  expect_riccati(SrUkf{walk}, SqrtGaussian<Vec<1>>{Vec<1>(0.0), Mat<1, 1>(10.0)});
}

}  // namespace test_riccati
}  // namespace uavkf
