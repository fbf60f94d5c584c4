// Madgwick (both magnetic references) and Mahony on synthetic data with exact truth: the
// Madgwick gradient against numerical differentiation, convergence to the true NED attitude
// with irregular sample times, Mahony's bias estimate, gyro-only propagation, and bad input
// (NaN, zero vectors, negative dt) that never reaches the state. In the allocation binary: the
// counting operator new (tests/support/counting_allocator.hpp) shows that an update does not allocate.
#include "support/counting_allocator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <type_traits>

#include <gtest/gtest.h>

#include "uavkf/core/so3.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/nav/mahony.hpp"

namespace uavkf::nav {
namespace test_complementary_filters {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Vec<3> kField_n{0.2, 0.0, 0.45};         // gauss, NED (dip ≈ 66°)
const Vec<3> kAccelAtRest_n{0.0, 0.0, -9.81};  // what an accelerometer at rest reads, in NED

Eigen::Quaterniond attitude(double roll_deg, double pitch_deg, double yaw_deg) {
  using Eigen::AngleAxisd;
  return Eigen::Quaterniond(AngleAxisd(yaw_deg * kDeg, Vec<3>::UnitZ()) *
                            AngleAxisd(pitch_deg * kDeg, Vec<3>::UnitY()) *
                            AngleAxisd(roll_deg * kDeg, Vec<3>::UnitX()));
}

TEST(MadgwickGradient, IsJacobianTransposeTimesResidual) {
  // f(q) = R(q)ᵀ d − s with the unit-form R = I + 2w[v]× + 2[v]×², q off the unit sphere too.
  const auto f = [](const Eigen::Vector4d& q, const Vec<3>& d, const Vec<3>& s) {
    const Mat<3, 3> K = so3::hat<double>(q.tail<3>());
    return Vec<3>((Mat<3, 3>::Identity() + 2.0 * q(0) * K + 2.0 * K * K).transpose() * d - s);
  };
  const Vec<3> d(0.4, 0.0, -0.8), s(0.1, 0.5, -0.3);
  for (const double scale : {1.0, 1.3}) {
    const Eigen::Vector4d q = scale * Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized();  // w,x,y,z
    Mat<3, 4> J;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector4d h = 1e-6 * Eigen::Vector4d::Unit(i);
      J.col(i) = (f(q + h, d, s) - f(q - h, d, s)) / 2e-6;
    }
    const Eigen::Vector4d analytic =  // Eigen order x, y, z, w
        detail::madgwick_gradient(Eigen::Quaterniond(q(0), q(1), q(2), q(3)), d, s);
    const Eigen::Vector4d numeric = J.transpose() * f(q, d, s);  // w, x, y, z
    EXPECT_LT((analytic.head<3>() - numeric.tail<3>()).norm(), 1e-8) << "|q| = " << scale;
    EXPECT_NEAR(analytic(3), numeric(0), 1e-8) << "|q| = " << scale;
  }
}

// GIVEN a body at rest at `truth` WHEN a filter starts 30° away and runs for `seconds` at
// 100-300 Hz (random sample spacing) THEN its q_nb (NED) is returned. Had a filter a frame
// wrong, it would leave the truth rather than converge to it.
template <class Filter>
Eigen::Quaterniond settle(Filter filter, const Eigen::Quaterniond& truth, bool with_mag, double seconds,
                          const Vec<3>& gyro_bias = Vec<3>::Zero()) {
  auto start = filter.state();
  const Eigen::AngleAxisd offset(30 * kDeg, Vec<3>::Ones().normalized());
  start.q_nb = truth * Eigen::Quaterniond(offset);
  filter.set_state(start);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> dt(1.0 / 300, 1.0 / 100);
  const Vec<3> accel = truth.conjugate() * kAccelAtRest_n, mag = truth.conjugate() * kField_n;
  for (double t = 0; t < seconds;) {
    const double h = dt(rng);
    const AttitudeUpdate r =
        with_mag ? filter.update(gyro_bias, accel, mag, h) : filter.update(gyro_bias, accel, h);
    EXPECT_TRUE(r.status == Status::Accepted && r.accel_used && r.mag_used == with_mag);
    t += h;
  }
  if constexpr (std::is_same_v<Filter, Mahony>) {
    EXPECT_LT((filter.state().gyro_bias_radps - gyro_bias).norm(), 1e-5);
  }
  return filter.q_nb();
}

double error_deg(const Eigen::Quaterniond& q, const Eigen::Quaterniond& truth) {
  return q.angularDistance(truth) / kDeg;
}

// The angle between the estimated and the true vertical in the body frame.
double tilt_error_deg(const Eigen::Quaterniond& q, const Eigen::Quaterniond& truth) {
  const Vec<3> down = q.conjugate() * Vec<3>::UnitZ();
  const Vec<3> true_down = truth.conjugate() * Vec<3>::UnitZ();
  return std::atan2(down.cross(true_down).norm(), down.dot(true_down)) / kDeg;
}

TEST(ComplementaryFilters, NineDConvergesToTheTrueNedAttitude) {
  const Eigen::Quaterniond truth = attitude(20, -10, 120);
  // Madgwick's normalised step keeps it moving by up to 2 β dt at the minimum (0.11° here).
  EXPECT_LT(error_deg(settle(Madgwick({.beta = 0.1}), truth, true, 60), truth), 0.15);
  // The halved reference has the same minimiser but leaves a radial gradient there, so its
  // step shrinks with the error; its heading is slow (τ ≈ 50 s at β = 0.1), hence β = 1.
  const MadgwickParams halved{.beta = 1.0, .mag_reference = MadgwickMagReference::HalvedAsOriginalC};
  EXPECT_LT(error_deg(settle(Madgwick(halved), truth, true, 60), truth), 1e-3);
  EXPECT_LT(error_deg(settle(Mahony({.kp = 5.0}), truth, true, 60), truth), 1e-6);
}

TEST(ComplementaryFilters, SixDConvergesInTilt) {
  const Eigen::Quaterniond truth = attitude(-25, 15, 40);
  EXPECT_LT(tilt_error_deg(settle(Madgwick({.beta = 0.1}), truth, false, 30), truth), 0.15);
  EXPECT_LT(tilt_error_deg(settle(Mahony({.kp = 1.0}), truth, false, 30), truth), 1e-6);
}

TEST(Mahony, EstimatesAConstantGyroBias) {
  const Eigen::Quaterniond truth = attitude(10, 5, -60);
  const Vec<3> bias(0.02, -0.01, 0.015);  // rad/s; settle() checks the estimate
  const Eigen::Quaterniond q = settle(Mahony({.kp = 5.0, .ki = 1.0}), truth, true, 60, bias);
  EXPECT_LT(error_deg(q, truth), 1e-3);
}

TEST(ComplementaryFilters, WithoutTheAccelerometerTheyIntegrateTheGyro) {
  // GIVEN 90°/s about z_b in steps of 0.5-1.5 ms and no accelerometer WHEN 1 s has passed
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> dt(0.5e-3, 1.5e-3);
  Madgwick m;
  Mahony h;
  const Vec<3> rate(0.0, 0.0, 90 * kDeg), zero = Vec<3>::Zero();
  double t = 0;
  while (t < 1.0) {
    const double step = std::min(dt(rng), 1.0 - t);
    EXPECT_FALSE(m.update(rate, zero, kField_n, step).accel_used);
    EXPECT_FALSE(h.update(rate, zero, kField_n, step).mag_used);
    t += step;
  }
  // THEN both have turned by 90° (first-order steps: error of order (ω dt)²)
  EXPECT_LT(m.q_nb().angularDistance(attitude(0, 0, 90)) / kDeg, 0.01);
  EXPECT_LT(h.q_nb().angularDistance(attitude(0, 0, 90)) / kDeg, 0.01);
}

template <class Filter>
void check_bad_input() {
  Filter f;
  const Vec<3> w(0.1, -0.2, 0.3), a(0.3, -0.2, -9.7), m = kField_n;
  f.update(w, a, m, 0.01);
  const auto before = f.state();
  const auto unchanged = [&] { return f.q_nb().coeffs() == before.q_nb.coeffs(); };
  // Rejected: the state is untouched.
  EXPECT_EQ(f.update(Vec<3>(kNaN, 0, 0), a, m, 0.01).status, Status::InvalidInput);
  EXPECT_EQ(f.update(w, a, m, -0.01).status, Status::InvalidInput);
  EXPECT_EQ(f.update(w, a, m, kNaN).status, Status::InvalidInput);
  EXPECT_TRUE(unchanged());
  EXPECT_EQ(f.update(w, a, m, 0.0).status, Status::Accepted);  // zero dt: nothing moves
  EXPECT_TRUE(unchanged());
  // A zero or non-finite magnetometer is a 6D update, exactly.
  for (const Vec<3>& bad_mag : {Vec<3>::Zero().eval(), Vec<3>(kNaN, 1, 1)}) {
    Filter six = f, nine = f;
    const AttitudeUpdate r = nine.update(w, a, bad_mag, 0.01);
    six.update(w, a, 0.01);
    EXPECT_TRUE(r.accel_used && !r.mag_used);
    EXPECT_EQ(nine.q_nb().coeffs(), six.q_nb().coeffs());
  }
  // Garbage of every kind: the attitude stays a finite unit quaternion.
  const double inf = std::numeric_limits<double>::infinity();
  const Vec<3> junk[] = {Vec<3>::Zero(), Vec<3>(kNaN, kNaN, kNaN), Vec<3>(inf, 0, 0),
                         Vec<3>(1e300, -1e300, 1e300), Vec<3>(1e-300, 0, 0)};
  for (const Vec<3>& x : junk)
    for (const Vec<3>& y : junk) {
      f.update(w, x, y, 0.01);
      f.update(x, y, m, 0.01);
      ASSERT_TRUE(f.q_nb().coeffs().allFinite());
      ASSERT_NEAR(f.q_nb().norm(), 1.0, 1e-12);
    }
  EXPECT_THROW(f.set_state({Eigen::Quaterniond(kNaN, 0, 0, 0)}), std::invalid_argument);
}

TEST(Madgwick, BadInputNeverReachesTheState) { check_bad_input<Madgwick>(); }
TEST(Mahony, BadInputNeverReachesTheState) { check_bad_input<Mahony>(); }

TEST(ComplementaryFilters, AnUpdateDoesNotAllocate) {
  Madgwick m({.beta = 0.1, .mag_reference = MadgwickMagReference::HalvedAsOriginalC});
  Mahony h({.kp = 0.5, .ki = 0.01});
  const Vec<3> w(0.1, -0.2, 0.3), a(0.5, 0.2, -9.7), b(0.1, 0.3, 0.4);
  const long before = test::g_allocations.load();
  for (int k = 0; k < 100; ++k) {
    m.update(w, a, b, 0.01);
    m.update(w, a, 0.01);
    h.update(w, a, b, 0.01);
    h.update(w, a, 0.01);
  }
  EXPECT_EQ(test::g_allocations.load() - before, 0);
}

}  // namespace test_complementary_filters
}  // namespace uavkf::nav
