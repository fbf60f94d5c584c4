// Filters on manifolds: attitude as a unit quaternion (EKF with numeric Jacobians and UKF with
// tangent-space sigma points), and angle residual wrapping in the UKF.
#include <numbers>

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_manifold_filters {

using Quat = Eigen::Quaterniond;

// Attitude driven by a known body rate ω (rad/s): q' = q ⊗ Exp(ω dt); the error is a
// body-frame rotation vector with random-walk noise of density σ_g (rad/√s).
struct GyroAttitude {
  using State = Quat;
  Vec<3> omega_b = Vec<3>(0.1, -0.2, 0.3);
  double sigma_g = 0.01;
  Quat operator()(const Quat& q, double dt) const {
    return (q * so3::exp<double>(Vec<3>(omega_b * dt))).normalized();
  }
  Mat<3, 3> Q(double dt) const { return sigma_g * sigma_g * dt * Mat<3, 3>::Identity(); }
};

// Two reference directions seen in the body frame (gravity and magnetic north): v_b = R(q)ᵀ v_n.
struct VectorObservations {
  static constexpr int kDim = 6;
  Vec<6> operator()(const Quat& q) const {
    Vec<6> z;
    z << q.conjugate() * Vec<3>(0, 0, 1), q.conjugate() * Vec<3>(1, 0, 0);
    return z;
  }
};

template <class Filter>
void expect_attitude_converges(const Filter& filter) {
  const GyroAttitude f;
  const VectorObservations h;
  const Mat<6, 6> R = 1e-4 * Mat<6, 6>::Identity();
  std::mt19937_64 g(9);
  Quat truth = so3::exp<double>(Vec<3>(0.5, -0.4, 2.5));
  Gaussian<Quat> b{Quat::Identity(), 1.0 * Mat<3, 3>::Identity()};  // ~150° initial error
  for (int k = 0; k < 300; ++k) {
    truth = f(truth, 0.01);
    ASSERT_EQ(filter.predict(b, 0.01), Status::Accepted);
    const Vec<6> z = test::sample<6>(h(truth), R, g);
    ASSERT_EQ(filter.update(b, h, z, R).status, Status::Accepted) << k;
    ASSERT_NEAR(b.mean.norm(), 1.0, 1e-12);
    ASSERT_TRUE(test::IsSymmetricPsd(b.cov));
  }
  const Vec<3> error = boxminus(truth, b.mean);
  // With 0.01 noise on unit vectors the attitude error is ~0.01/√(rows) rad; allow 3σ + bias.
  EXPECT_LT(error.norm(), 0.02);
  EXPECT_LT(error.dot(b.cov.llt().solve(error)), chi_square_quantile(0.999, 3));
}

TEST(ManifoldFilters, EkfOnQuaternionConvergesFromLargeError) {
  expect_attitude_converges(Ekf{GyroAttitude{}, EkfOptions{.iterations = 3}});
}

TEST(ManifoldFilters, UkfOnQuaternionConvergesFromLargeError) {
  expect_attitude_converges(Ukf{GyroAttitude{}});
}

TEST(ManifoldFilters, UkfBearingResidualWrapsAcrossPi) {
  // A target passing behind the sensor crosses the ±π bearing line.
  const ConstantVelocity<2> cv{.q = 0.01};
  const RangeBearing h;
  const Mat<2, 2> R = Vec<2>(0.25, 1e-4).asDiagonal();
  Gaussian<Vec<4>> b{Vec<4>(-50.0, 5.0, 0.0, -1.0), Vec<4>(1, 1, 0.1, 0.1).asDiagonal()};
  const Ukf ukf{cv};
  Vec<4> truth = b.mean;
  double largest_innovation = 0.0;
  for (int k = 0; k < 100; ++k) {
    truth = cv(truth, 0.1);
    ASSERT_EQ(ukf.predict(b, 0.1), Status::Accepted);
    const Vec<2> z = h(truth);  // bearing jumps from +π to −π at y = 0
    const auto report = ukf.update(b, h, z, R);
    ASSERT_EQ(report.status, Status::Accepted);
    largest_innovation = std::max(largest_innovation, std::abs(report.innovation(1)));
  }
  EXPECT_LT(truth(1), 0.0);  // it did cross
  EXPECT_LT(largest_innovation, 0.05);
  EXPECT_LT((truth - b.mean).head<2>().norm(), 1.0);
}

// Attitude + a constant 3-vector (e.g. a gyro bias), observed directly.
using AttitudeBias = Product<Quat, Vec<3>>;
struct ConstantAttitudeBias {
  using State = AttitudeBias;
  AttitudeBias operator()(const AttitudeBias& x, double) const { return x; }
  Mat<6, 6> Q(double dt) const { return 1e-6 * dt * Mat<6, 6>::Identity(); }
};
struct BiasObservation {
  static constexpr int kDim = 3;
  Vec<3> operator()(const AttitudeBias& x) const { return x.get<1>(); }
};

TEST(ManifoldFilters, ProductStateUkfKeepsVectorPartEuclidean) {
  // The vector block converges on its own; the unobserved attitude stays where it was.
  const Ukf ukf{ConstantAttitudeBias{}};
  Gaussian<AttitudeBias> b{AttitudeBias(Quat::Identity(), Vec<3>::Zero()), Mat<6, 6>::Identity()};
  for (int k = 0; k < 50; ++k) {
    ASSERT_EQ(ukf.predict(b, 0.1), Status::Accepted);
    ASSERT_EQ(ukf.update(b, BiasObservation{}, Vec<3>(0.1, -0.2, 0.3), 1e-4 * Mat<3, 3>::Identity()).status,
              Status::Accepted);
  }
  EXPECT_LT(test::max_abs_diff(b.mean.get<1>(), Vec<3>(0.1, -0.2, 0.3)), 1e-3);
  EXPECT_LT(boxminus(b.mean.get<0>(), Quat::Identity()).norm(), 1e-12);
}

}  // namespace test_manifold_filters
}  // namespace uavkf
