// The quadrotor rigid body against closed forms: hover, free fall, torque-free rotation
// (angular momentum and energy conserved), the sign conventions of the X configuration, and
// the first-order motor response.
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "uavkf/sim/quadrotor.hpp"

namespace uavkf::sim {
namespace test_quadrotor {

constexpr double kDt = 1e-3;  // s, the simulator's 1 kHz step

// Drag off, for the conservation tests.
QuadrotorParams without_drag(QuadrotorParams p) {
  p.linear_drag_nspm.setZero();
  p.rotor_drag_nspmrad = 0.0;
  return p;
}

TEST(Quadrotor, HoverThrustEqualsWeightAndTheVehicleStaysPut) {
  for (const QuadrotorParams& params : {quadrotor_450mm(), crazyflie_2_1()}) {
    const QuadrotorDynamics quad(params);
    const double w = quad.hover_rotor_speed();
    QuadrotorState x;
    x.rotor_speed_radps = Vec4::Constant(w);
    const Wrench f = quad.wrench(x, Vec3::Zero());
    EXPECT_NEAR(-f.force_b.z(), params.mass_kg * params.gravity_mps2,
                1e-12 * params.mass_kg * params.gravity_mps2);
    EXPECT_LT(f.torque_b.norm(), 1e-15);  // the X layout and the spin pairs cancel
    for (int k = 0; k < 5000; ++k) x = quad.step(x, Vec4::Constant(w), Vec3::Zero(), kDt);
    EXPECT_LT(x.p_n.norm(), 1e-9);  // 5 s of hover: round-off only
    EXPECT_LT(x.omega_b.norm(), 1e-12);
  }
  EXPECT_GT(QuadrotorDynamics(crazyflie_2_1()).hover_rotor_speed(), 1000.0);  // ≈ 1760 rad/s
  EXPECT_LT(QuadrotorDynamics(crazyflie_2_1()).hover_rotor_speed(), 2000.0);
}

// Rotors stopped, no drag: p_z = ½ g t², v_z = g t. RK4 integrates a quadratic exactly, so
// the tolerance is round-off over 2000 steps.
TEST(Quadrotor, FreeFallIsExact) {
  const QuadrotorDynamics quad(without_drag(quadrotor_450mm()));
  QuadrotorState x;
  for (int k = 0; k < 2000; ++k) x = quad.step(x, Vec4::Zero(), Vec3::Zero(), kDt);
  const double t = 2.0, g = quad.params().gravity_mps2;
  EXPECT_NEAR(x.p_n.z(), 0.5 * g * t * t, 1e-9);
  EXPECT_NEAR(x.v_n.z(), g * t, 1e-10);
  EXPECT_LT(x.p_n.head<2>().norm(), 1e-15);
}

// Torque-free rigid body with three different moments of inertia, spun about a stable-ish
// mixed axis: the angular momentum in NED, R_nb J ω_b, and the energy ½ ωᵀ J ω are invariants
// of Euler's equations. RK4 at 1 kHz keeps both to 1e-9 relative over 10 s.
TEST(Quadrotor, TorqueFreeRotationConservesAngularMomentumAndEnergy) {
  QuadrotorParams p = without_drag(quadrotor_450mm());
  p.inertia_kgm2 = Vec3{0.02, 0.03, 0.05};
  const QuadrotorDynamics quad(p);
  QuadrotorState x;
  x.omega_b = Vec3{1.0, 0.5, 2.0};
  auto momentum = [&](const QuadrotorState& s) {
    return Vec3(s.q_nb * p.inertia_kgm2.cwiseProduct(s.omega_b));
  };
  auto energy = [&](const QuadrotorState& s) {
    return 0.5 * s.omega_b.dot(p.inertia_kgm2.cwiseProduct(s.omega_b));
  };
  const Vec3 L0 = momentum(x);
  const double E0 = energy(x);
  for (int k = 0; k < 10000; ++k) {
    x = quad.step(x, Vec4::Zero(), Vec3::Zero(), kDt);
    ASSERT_NEAR(x.q_nb.norm(), 1.0, 1e-15);
  }
  EXPECT_LT((momentum(x) - L0).norm() / L0.norm(), 1e-9);
  EXPECT_LT(std::abs(energy(x) - E0) / E0, 1e-9);
  EXPECT_GT((x.omega_b - Vec3{1.0, 0.5, 2.0}).norm(), 0.1);  // it did tumble
}

TEST(Quadrotor, SignConventionsOfTheXConfiguration) {
  const QuadrotorDynamics quad(quadrotor_450mm());
  const double w = quad.hover_rotor_speed();
  QuadrotorState x;
  // GIVEN the CCW pair (0, 1) faster THEN the body yaws positive about z_b (down: clockwise
  // seen from above).
  x.rotor_speed_radps = Vec4{w + 50, w + 50, w - 50, w - 50};
  EXPECT_GT(quad.wrench(x, Vec3::Zero()).torque_b.z(), 0.0);
  // GIVEN the right rotors (0 front-right, 3 rear-right) faster THEN the right side rises:
  // a negative roll torque about x_b (forward).
  x.rotor_speed_radps = Vec4{w + 50, w - 50, w - 50, w + 50};
  EXPECT_LT(quad.wrench(x, Vec3::Zero()).torque_b.x(), 0.0);
  // GIVEN the front rotors (0, 2) faster THEN the nose rises: a positive pitch torque.
  x.rotor_speed_radps = Vec4{w + 50, w - 50, w + 50, w - 50};
  EXPECT_GT(quad.wrench(x, Vec3::Zero()).torque_b.y(), 0.0);
  // Drag opposes the air-relative velocity.
  x.rotor_speed_radps = Vec4::Constant(w);
  x.v_n = Vec3{5.0, 0.0, 0.0};
  EXPECT_LT(quad.wrench(x, Vec3::Zero()).force_b.x(), 0.0);
  EXPECT_NEAR(quad.wrench(x, Vec3{5.0, 0.0, 0.0}).force_b.x(), 0.0, 1e-12);  // moving with the wind
}

// ω(t) = ω_cmd (1 − e^(−t/τ)) from rest: 63.2% at t = τ. RK4 error at 1 ms on a 33 ms time
// constant is O((dt/τ)⁵) ≈ 1e-8 relative.
TEST(Quadrotor, MotorsFollowAFirstOrderLag) {
  const QuadrotorDynamics quad(quadrotor_450mm());
  const double tau = quad.params().motor_time_constant_s;
  QuadrotorState x;
  const Vec4 command = Vec4::Constant(800.0);
  const int steps = static_cast<int>(std::round(tau / kDt));
  for (int k = 0; k < steps; ++k) x = quad.step(x, command, Vec3::Zero(), kDt);
  const double t = steps * kDt;
  EXPECT_NEAR(x.rotor_speed_radps(0), 800.0 * (1.0 - std::exp(-t / tau)), 1e-5);
  // Commands beyond the rotor's range saturate.
  for (int k = 0; k < 2000; ++k) x = quad.step(x, Vec4::Constant(1e5), Vec3::Zero(), kDt);
  EXPECT_NEAR(x.rotor_speed_radps(0), quad.params().rotor_speed_max_radps, 1e-6);
}

TEST(Quadrotor, RejectsNonPhysicalParameters) {
  QuadrotorParams p;
  p.mass_kg = 0.0;
  EXPECT_THROW(QuadrotorDynamics{p}, std::invalid_argument);
  p = QuadrotorParams{};
  p.inertia_kgm2.y() = -1.0;
  EXPECT_THROW(QuadrotorDynamics{p}, std::invalid_argument);
}

}  // namespace test_quadrotor
}  // namespace uavkf::sim
