// The DARE solver against a closed form, against the Kalman filter's steady state (the same
// equation by duality) and by its own residual on the hover LQR's 15-state model.
#include <cmath>

#include <Eigen/Eigenvalues>

#include "gtest/gtest.h"
#include "uavkf/control/dare.hpp"
#include "uavkf/control/hover_lqr.hpp"
#include "uavkf/core.hpp"

namespace uavkf::control {
namespace test_dare {

// x' = a x + b u, cost Σ q x² + r u²: P solves b²P² + (r(1 − a²) − q b²) P − q r = 0, the
// positive root; K = a b P / (r + b² P).
TEST(Dare, GivenAScalarPlantThenPAndKAreTheClosedForm) {
  for (const double a : {0.5, 1.0, 1.3}) {
    const double b = 0.7, q = 2.0, r = 0.4;
    const double c = r * (1.0 - a * a) - q * b * b;
    const double P = (-c + std::sqrt(c * c + 4.0 * b * b * q * r)) / (2.0 * b * b);
    const auto s = solve_dare<1, 1>(Mat<1, 1>(a), Mat<1, 1>(b), Mat<1, 1>(q), Mat<1, 1>(r));
    ASSERT_EQ(s.status, Status::Accepted) << "a = " << a;
    EXPECT_NEAR(s.P(0, 0), P, 1e-12 * P) << "a = " << a;
    EXPECT_NEAR(s.K(0, 0), a * b * P / (r + b * b * P), 1e-12) << "a = " << a;
    EXPECT_LT(std::abs(a - b * s.K(0, 0)), 1.0) << "the closed loop is stable";
  }
}

// The Kalman filter's predicted covariance converges to the DARE's solution for (Fᵀ, Hᵀ, Q, R):
// a constant-velocity target observed in position, iterated by the library's Kf.
TEST(Dare, GivenAKalmanFilterThenItsSteadyStateIsTheDualDare) {
  const double dt = 0.1;
  Mat<2, 2> F;
  F << 1.0, dt, 0.0, 1.0;
  Mat<2, 2> Q;
  Q << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
  Q *= 0.5;
  const Mat<1, 2> H(1.0, 0.0);
  const Mat<1, 1> R(0.25);
  const LinearProcess<2> process{F, Q};
  const LinearObservation<1, 2> position{H};
  const Kf kf{process};
  Gaussian<Vec<2>> b{Vec<2>::Zero(), Mat<2, 2>::Identity() * 100.0};
  Mat<2, 2> predicted;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(kf.predict(b, dt), Status::Accepted);
    predicted = b.cov;
    ASSERT_EQ(kf.update(b, position, Vec<1>(0.0), R).status, Status::Accepted);
  }
  const auto s = solve_dare<2, 1>(F.transpose(), H.transpose(), Q, R);
  ASSERT_EQ(s.status, Status::Accepted);
  // Both converge to machine precision: the KF geometrically over 2000 steps, the doubling in ~12.
  EXPECT_LT((s.P - predicted).norm(), 1e-10 * predicted.norm());
  EXPECT_LT(s.iterations, 30);
  // The DARE's gain is the transposed steady predictor gain F P Hᵀ (H P Hᵀ + R)⁻¹.
  const Mat<2, 1> L = F * predicted * H.transpose() / (H * predicted * H.transpose() + R)(0, 0);
  EXPECT_LT((s.K.transpose() - L).norm(), 1e-9 * L.norm());
}

TEST(Dare, GivenTheHoverModelAtOneKilohertzThenTheResidualVanishesAndTheLoopIsStable) {
  const sim::QuadrotorParams vehicle = sim::quadrotor_450mm();
  const HoverModel m = hover_model(vehicle, 1e-3);
  const HoverLqrController lqr(vehicle, 1e-3);
  const Mat<kLqrStates, kLqrStates> Q = Mat<kLqrStates, kLqrStates>::Identity();
  const Mat<kLqrInputs, kLqrInputs> R = Mat<kLqrInputs, kLqrInputs>::Identity();
  const auto s = solve_dare(m.A, m.B, Q, R);
  ASSERT_EQ(s.status, Status::Accepted);
  EXPECT_LE(s.iterations, 20);  // measured: 16 doublings (2^16 steps of the recursion)
  const Mat<kLqrStates, kLqrStates> P = s.P;
  const Mat<kLqrStates, kLqrStates> residual =
      m.A.transpose() * P * m.A -
      m.A.transpose() * P * m.B * (R + m.B.transpose() * P * m.B).inverse() * m.B.transpose() * P * m.A + Q -
      P;
  EXPECT_LT(residual.norm(), 1e-9 * P.norm());
  for (const auto& K : {s.K, lqr.gain()}) {
    const Eigen::Matrix<double, kLqrStates, kLqrStates> closed = m.A - m.B * K;
    EXPECT_LT(closed.eigenvalues().cwiseAbs().maxCoeff(), 1.0);
  }
}

// The discretisation is the exact zero-order hold (A is nilpotent, so the series ends): one
// step of dt equals 20,000 steps of dt/20,000, which a truncated series would miss by its
// dropped term (the A⁴ dt⁴/4! one alone is ~1e-6 of the state here).
TEST(Dare, GivenTheHoverModelThenTheDiscretisationIsTheExactZeroOrderHold) {
  const sim::QuadrotorParams vehicle = sim::quadrotor_450mm();
  const double dt = 0.05;
  const HoverModel m = hover_model(vehicle, dt);
  Vec<kLqrStates> x = Vec<kLqrStates>::LinSpaced(kLqrStates, -1.0, 1.0);
  const Vec<kLqrInputs> u(0.5, -0.02, 0.03, 0.01);
  const Vec<kLqrStates> exact = m.A * x + m.B * u;
  const HoverModel tiny = hover_model(vehicle, dt / 20000.0);
  for (int k = 0; k < 20000; ++k) x = tiny.A * x + tiny.B * u;
  EXPECT_LT((x - exact).norm(), 1e-9 * exact.norm());
}

TEST(Dare, GivenBadInputThenAStatusAndNoSolution) {
  const Mat<1, 1> one(1.0);
  EXPECT_EQ((solve_dare<1, 1>(Mat<1, 1>(NAN), one, one, one).status), Status::InvalidInput);
  EXPECT_EQ((solve_dare<1, 1>(one, one, one, Mat<1, 1>(-1.0)).status), Status::InvalidInput);
  Mat<2, 2> asymmetric;
  asymmetric << 1.0, 0.5, 0.0, 1.0;
  EXPECT_EQ((solve_dare<2, 1>(Mat<2, 2>::Identity(), Mat<2, 1>(1.0, 0.0), asymmetric, one).status),
            Status::InvalidInput);
  // An unstable mode the input cannot reach: no stabilising solution.
  const auto s = solve_dare<1, 1>(Mat<1, 1>(2.0), Mat<1, 1>(0.0), one, one);
  EXPECT_EQ(s.status, Status::NumericalFailure);
  EXPECT_FALSE(s.P.allFinite());
}

}  // namespace test_dare
}  // namespace uavkf::control
