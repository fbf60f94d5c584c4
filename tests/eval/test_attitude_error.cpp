// The BROAD error metric on closed-form rotations: q_err = R_z(a) ⊗ R_h(b) (a heading error a
// about the vertical after a tilt b about a horizontal axis) has w = cos(a/2) cos(b/2),
// z = sin(a/2) cos(b/2), so heading = a, inclination = b, total = 2 acos(cos(a/2) cos(b/2)).
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <gtest/gtest.h>

#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/io/broad.hpp"

namespace uavkf::eval {
namespace test_attitude_error {

constexpr double kDeg = std::numbers::pi / 180.0;
using Q = Eigen::Quaterniond;
using Eigen::AngleAxisd;
using Eigen::Vector3d;

// Some attitude of the body in the world, away from every axis.
const Q kRef = Q(AngleAxisd(0.7, Vector3d(0.3, -0.5, 0.8).normalized()));

TEST(AttitudeError, APureHeadingErrorIsAllHeading) {
  const Q est = Q(AngleAxisd(10 * kDeg, Vector3d::UnitZ())) * kRef;
  const AttitudeError e = attitude_error(est, kRef);
  EXPECT_NEAR(e.heading_rad / kDeg, 10.0, 1e-9);
  EXPECT_NEAR(e.inclination_rad / kDeg, 0.0, 1e-5);  // acos near 1: ~√ε
  EXPECT_NEAR(e.total_rad / kDeg, 10.0, 1e-9);
}

TEST(AttitudeError, APureTiltIsAllInclination) {
  for (const Vector3d& axis : {Vector3d(1.0, 0.0, 0.0), Vector3d(1.0, -2.0, 0.0).normalized()}) {
    const Q est = Q(AngleAxisd(10 * kDeg, axis)) * kRef;
    const AttitudeError e = attitude_error(est, kRef);
    EXPECT_NEAR(e.heading_rad / kDeg, 0.0, 1e-9);
    EXPECT_NEAR(e.inclination_rad / kDeg, 10.0, 1e-6);
    EXPECT_NEAR(e.total_rad / kDeg, 10.0, 1e-9);
  }
}

TEST(AttitudeError, HeadingAfterTiltSplitsExactly) {
  const double a = 25 * kDeg, b = 8 * kDeg;
  const Q err = Q(AngleAxisd(a, Vector3d::UnitZ())) * Q(AngleAxisd(b, Vector3d(0.6, 0.8, 0.0)));
  const AttitudeError e = attitude_error(err * kRef, kRef);
  EXPECT_NEAR(e.heading_rad, a, 1e-12);
  EXPECT_NEAR(e.inclination_rad, b, 1e-7);
  EXPECT_NEAR(e.total_rad, 2.0 * std::acos(std::cos(a / 2) * std::cos(b / 2)), 1e-12);
}

TEST(AttitudeError, DoesNotDependOnSignScaleOrBodyFrame) {
  const Q err(AngleAxisd(12 * kDeg, Vector3d(0.2, 0.4, 0.9).normalized()));
  const AttitudeError e = attitude_error(err * kRef, kRef);
  const Q body(AngleAxisd(1.1, Vector3d(-0.4, 0.1, 0.3).normalized()));
  Q scaled = err * kRef;
  scaled.coeffs() *= -3.0;  // −3 q: the same rotation
  const AttitudeError f = attitude_error(scaled * body, kRef * body);
  EXPECT_NEAR(f.total_rad, e.total_rad, 1e-12);
  EXPECT_NEAR(f.heading_rad, e.heading_rad, 1e-12);
  EXPECT_NEAR(f.inclination_rad, e.inclination_rad, 1e-7);
}

TEST(AttitudeError, IsTheSameInNedAndEnu) {
  const Q enu_from_ned(0.0, std::numbers::sqrt2 / 2, std::numbers::sqrt2 / 2, 0.0);
  const Q est = Q(AngleAxisd(0.3, Vector3d(0.1, 0.9, -0.4).normalized())) * kRef;
  const AttitudeError ned = attitude_error(est, kRef);
  const AttitudeError enu = attitude_error(enu_from_ned * est, enu_from_ned * kRef);
  EXPECT_NEAR(enu.total_rad, ned.total_rad, 1e-12);
  EXPECT_NEAR(enu.heading_rad, ned.heading_rad, 1e-12);
  EXPECT_NEAR(enu.inclination_rad, ned.inclination_rad, 1e-7);
}

// A trial of six samples: two at rest (not counted), one with its markers lost.
io::BroadTrial small_trial() {
  io::BroadTrial t;
  t.movement = {0, 1, 1, 1, 0, 1};
  t.log.truth.resize(6);  // only q_nb matters here
  for (int k = 0; k < 6; ++k)
    t.log.truth[k].q_nb = Q(AngleAxisd(0.2 * k, Vector3d(1.0, 2.0, 3.0).normalized()));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  t.log.truth[2].q_nb = Q(nan, nan, nan, nan);
  return t;
}

TEST(BroadAttitudeRmse, CountsMovementSamplesWithAReferenceOnly) {
  const io::BroadTrial t = small_trial();
  // GIVEN estimates 10° off in heading while moving (NED: about z_n) and 90° off at rest
  std::vector<Q> est;
  for (std::size_t k = 0; k < 6; ++k) {
    const double heading = t.movement[k] ? 10 * kDeg : 90 * kDeg;
    est.push_back(Q(AngleAxisd(heading, Vector3d::UnitZ())) * t.log.truth[k].q_nb);
  }
  // WHEN the BROAD RMSE is taken THEN the rest and the lost sample do not count
  const AttitudeRmse r = broad_attitude_rmse(est, t.log.truth, t.movement);
  EXPECT_EQ(r.samples, 3u);
  EXPECT_NEAR(r.heading_rmse_deg, 10.0, 1e-9);
  EXPECT_NEAR(r.total_rmse_deg, 10.0, 1e-9);
  EXPECT_NEAR(r.inclination_rmse_deg, 0.0, 1e-5);
}

TEST(BroadAttitudeRmse, RmsOfUnequalErrors) {
  const io::BroadTrial t = small_trial();
  std::vector<Q> est;
  const double tilt_deg[6] = {0, 3, 0, 4, 0, 0};  // counted: 3, 4, 0 -> RMS 5/√3
  for (std::size_t k = 0; k < 6; ++k)
    est.push_back(Q(AngleAxisd(tilt_deg[k] * kDeg, Vector3d::UnitX())) * t.log.truth[k].q_nb);
  const AttitudeRmse r = broad_attitude_rmse(est, t.log.truth, t.movement);
  EXPECT_NEAR(r.inclination_rmse_deg, 5.0 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(r.heading_rmse_deg, 0.0, 1e-9);
}

TEST(BroadAttitudeRmse, AReferenceThatIsNoRotationIsSkippedNotScored) {
  io::BroadTrial t = small_trial();
  // GIVEN a zero quaternion and one of norm 2 as references while moving
  t.log.truth[1].q_nb = Q(0.0, 0.0, 0.0, 0.0);
  t.log.truth[3].q_nb = Q(2.0, 0.0, 0.0, 0.0);
  std::vector<Q> est;
  for (std::size_t k = 0; k < 6; ++k)
    est.push_back(Q(AngleAxisd(10 * kDeg, Vector3d::UnitZ())) * t.log.truth[k].q_nb.normalized());
  // WHEN scored THEN only sample 5 counts (not 180 deg for the zero one)
  const AttitudeRmse r = broad_attitude_rmse(est, t.log.truth, t.movement);
  EXPECT_EQ(r.samples, 1u);
  EXPECT_NEAR(r.total_rmse_deg, 10.0, 1e-9);
}

TEST(BroadAttitudeRmse, NoCountedSampleIsNaNAndWrongSizeThrows) {
  io::BroadTrial t = small_trial();
  std::vector<Q> est(6, Q::Identity());
  t.movement.assign(6, 0);
  const AttitudeRmse r = broad_attitude_rmse(est, t.log.truth, t.movement);
  EXPECT_EQ(r.samples, 0u);
  EXPECT_TRUE(std::isnan(r.total_rmse_deg));
  est.pop_back();
  EXPECT_THROW(broad_attitude_rmse(est, t.log.truth, t.movement), std::invalid_argument);
}

}  // namespace test_attitude_error
}  // namespace uavkf::eval
