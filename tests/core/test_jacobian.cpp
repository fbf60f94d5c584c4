// Jacobians: automatic (dual numbers) == analytic == central differences, and the dispatch
// that picks the analytic one when a model provides it.
#include <cmath>

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "uavkf/core/model.hpp"
#include "uavkf/core/so3.hpp"
#include "uavkf/models/range_bearing.hpp"

namespace uavkf {
namespace test_jacobian {

// Range-bearing with a hand-derived Jacobian, beside the templated model it mirrors.
struct AnalyticRangeBearing {
  static constexpr int kDim = 2;
  mutable int analytic_calls = 0;
  Vec<2> operator()(const Vec<4>& x, Mat<2, 4>* J_zx = nullptr) const {
    const double r2 = x(0) * x(0) + x(1) * x(1), r = std::sqrt(r2);
    if (J_zx) {
      ++analytic_calls;
      *J_zx << x(0) / r, x(1) / r, 0, 0, -x(1) / r2, x(0) / r2, 0, 0;
    }
    return Vec<2>(r, std::atan2(x(1), x(0)));
  }
};

// A damped pendulum, x = [θ (rad), ω (rad/s)], Euler step; templated for automatic Jacobians.
struct Pendulum {
  using State = Vec<2>;
  double g_over_l = 9.81;  ///< 1/s²
  double damping = 0.1;    ///< 1/s
  template <class T>
  VecT<T, 2> operator()(const VecT<T, 2>& x, double dt) const {
    using std::sin;
    return VecT<T, 2>(x(0) + dt * x(1), x(1) - dt * (g_over_l * sin(x(0)) + damping * x(1)));
  }
  Mat<2, 2> Q(double dt) const { return 1e-4 * dt * Mat<2, 2>::Identity(); }
};

TEST(Jacobian, AutomaticEqualsAnalyticEqualsNumericForRangeBearing) {
  const RangeBearing templated;
  const AnalyticRangeBearing analytic;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<4> x = 10.0 * test::randn<4>();
    Mat<2, 4> J_auto, J_analytic;
    const Vec<2> z_auto = measure_with_jacobian(templated, x, J_auto);
    const Vec<2> z_analytic = measure_with_jacobian(analytic, x, J_analytic);
    const Mat<2, 4> J_numeric = numeric_jacobian([&](const Vec<4>& v) { return templated(v); }, x);
    EXPECT_LT(test::max_abs_diff(z_auto, z_analytic), 1e-12);
    // Dual numbers are exact to rounding; differences have O(h²) + O(eps/h) ≈ 1e-9 error here.
    EXPECT_LT(test::max_abs_diff(J_auto, J_analytic), 1e-12);
    EXPECT_LT(test::max_abs_diff(J_numeric, J_analytic), 1e-7);
  }
  EXPECT_EQ(analytic.analytic_calls, 20);  // the dispatch used the model's own Jacobian
}

TEST(Jacobian, ProcessModelAutomaticMatchesClosedForm) {
  const Pendulum f;
  const Vec<2> x(0.7, -0.3);
  const double dt = 0.01;
  Mat<2, 2> J;
  const Vec<2> y = propagate_with_jacobian(f, x, dt, J);
  Mat<2, 2> expected;
  expected << 1.0, dt, -dt * f.g_over_l * std::cos(x(0)), 1.0 - dt * f.damping;
  EXPECT_LT(test::max_abs_diff(J, expected), 1e-15);
  EXPECT_LT(test::max_abs_diff(y, f(x, dt)), 1e-15);
}

TEST(Jacobian, AutomaticWorksForDynamicSizes) {
  const auto h = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    VecT<T, Dynamic> z(2);
    z(0) = x(0) * x(1);
    z(1) = x(2) * x(2) + T(3.0);
    return z;
  };
  VecX x(3);
  x << 1.5, -2.0, 0.5;
  const auto [z, J] = autodiff_jacobian(h, x);
  MatX expected(2, 3);
  expected << -2.0, 1.5, 0.0, 0.0, 0.0, 1.0;
  EXPECT_LT(test::max_abs_diff(J, expected), 1e-15);
  EXPECT_DOUBLE_EQ(z(1), 3.25);
}

TEST(Jacobian, NumericOnQuaternionManifoldMatchesRightJacobianIdentity) {
  // For f(q) = q (identity map on the manifold), ∂(f(q ⊞ δ) ⊟ f(q))/∂δ = I.
  const Eigen::Quaterniond q = so3::exp<double>(Vec<3>(0.4, -0.1, 1.1));
  const Mat<3, 3> J = numeric_jacobian([](const Eigen::Quaterniond& p) { return p; }, q);
  EXPECT_LT(test::max_abs_diff(J, Mat<3, 3>::Identity()), 1e-9);
}

}  // namespace test_jacobian
}  // namespace uavkf
