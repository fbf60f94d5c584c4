// Manifold traits: quaternion Exp/Log and boxplus/boxminus, right Jacobians against finite
// differences, product states.
#include <numbers>

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "uavkf/core/jacobian.hpp"
#include "uavkf/core/product.hpp"
#include "uavkf/core/so3.hpp"

namespace uavkf {
namespace test_manifold {

using Quat = Eigen::Quaterniond;

Quat random_quaternion() { return so3::exp<double>(test::randn<3>() * 1.5); }

TEST(So3, ExpOfRotationVectorMatchesAngleAxis) {
  const Vec<3> phi(0.3, -1.2, 0.7);
  const Quat expected(Eigen::AngleAxisd(phi.norm(), phi.normalized()));
  EXPECT_LT(so3::exp<double>(phi).angularDistance(expected), 1e-14);
}

TEST(So3, LogInvertsExpIncludingNearZeroAndNearPi) {
  for (double angle : {0.0, 1e-12, 1e-6, 0.5, 2.0, std::numbers::pi - 1e-9}) {
    const Vec<3> phi = angle * Vec<3>(1.0, -2.0, 0.5).normalized();
    EXPECT_LT(test::max_abs_diff(so3::log<double>(so3::exp<double>(phi)), phi), 1e-12) << "angle " << angle;
  }
}

TEST(So3, LogPicksTheShorterRotationForNegatedQuaternion) {
  const Vec<3> phi(0.1, 0.2, -0.3);
  const Quat q = so3::exp<double>(phi);
  const Quat minus_q(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_LT(test::max_abs_diff(so3::log<double>(minus_q), phi), 1e-14);
}

TEST(QuaternionManifold, BoxplusBoxminusRoundTrip) {
  for (int trial = 0; trial < 100; ++trial) {
    const Quat q = random_quaternion();
    Vec<3> d = test::randn<3>();
    if (d.norm() > 3.0) d *= 3.0 / d.norm();  // inside the chart |d| < π
    const Quat p = boxplus(q, d);
    EXPECT_LT(test::max_abs_diff(boxminus(p, q), d), 1e-12);
    EXPECT_LT(boxplus(q, boxminus(p, q)).angularDistance(p), 1e-12);
    EXPECT_NEAR(p.norm(), 1.0, 1e-15);
  }
}

TEST(QuaternionManifold, BoxplusZeroIsIdentity) {
  const Quat q = random_quaternion();
  EXPECT_LT(boxplus(q, Vec<3>::Zero()).angularDistance(q), 1e-15);
  EXPECT_LT(boxminus(q, q).norm(), 1e-15);
}

TEST(So3, RightJacobianMatchesFiniteDifferences) {
  // Jr(φ) = ∂ Log(Exp(φ)⁻¹ Exp(φ + δ)) / ∂δ at δ = 0.
  for (const Vec<3>& phi : {Vec<3>(0.3, -0.2, 0.9), Vec<3>(1e-8, 0.0, 0.0), Vec<3>(2.0, 1.0, -1.0)}) {
    const Quat q0 = so3::exp<double>(phi);
    const Mat<3, 3> numeric = numeric_jacobian(
        [&](const Vec<3>& p) { return Vec<3>(so3::log<double>(q0.conjugate() * so3::exp<double>(p))); }, phi);
    EXPECT_LT(test::max_abs_diff(so3::right_jacobian(phi), numeric), 1e-8) << phi.transpose();
    EXPECT_LT(test::max_abs_diff(so3::right_jacobian_inverse(phi) * so3::right_jacobian(phi),
                                 Mat<3, 3>::Identity()),
              1e-10);
  }
}

TEST(ProductManifold, OffsetsAndRoundTrip) {
  using X = Product<Quat, Vec<3>, Vec<2>>;
  static_assert(kDof<X> == 8);
  static_assert(X::offset<0> == 0 && X::offset<1> == 3 && X::offset<2> == 6);
  const X x(random_quaternion(), test::randn<3>(), test::randn<2>());
  const Vec<8> d = 0.5 * test::randn<8>();
  const X y = boxplus(x, d);
  EXPECT_LT(test::max_abs_diff(boxminus(y, x), d), 1e-12);
  EXPECT_LT(test::max_abs_diff(y.get<1>(), Vec<3>(x.get<1>() + d.segment<3>(3))), 1e-15);
  static_assert(!Manifold<X>::kEuclidean);
  static_assert(Manifold<Product<Vec<2>, Vec<1>>>::kEuclidean);
}

}  // namespace test_manifold
}  // namespace uavkf
