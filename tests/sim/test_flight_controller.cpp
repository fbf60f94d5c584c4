// The cascaded controller flies the simulated 450 mm quadrotor (1 kHz, motor lag and drag on)
// along each trajectory kind. Thresholds are the measured figures (printed) with a margin of
// about 2x: hover 8.8 mm, step 4.8 mm with 28 mm overshoot, circle 31 mm RMS, figure-eight
// 32 mm RMS, waypoints 12 mm, wind 1.7 mm.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "uavkf/sim/flight_controller.hpp"

namespace uavkf::sim {
namespace test_flight_controller {

constexpr double kDt = 1e-3;

struct Flight {
  double final_error_m = 0.0;    ///< |p − p_ref| at the end
  double tracking_rms_m = 0.0;   ///< RMS of |p − p_ref| from `score_from_s` on
  double max_overshoot_m = 0.0;  ///< largest position beyond the final reference along x
  bool finite = true;
};

Flight fly(const Trajectory& trajectory, double duration_s, double score_from_s, QuadrotorState x = {},
           const Vec3& wind_n = Vec3::Zero()) {
  const QuadrotorDynamics quad(quadrotor_450mm());
  FlightController controller(quad);
  if (x.rotor_speed_radps.isZero()) x.rotor_speed_radps = Vec4::Constant(quad.hover_rotor_speed());
  Flight out;
  double sq = 0.0;
  int n = 0;
  const int steps = static_cast<int>(std::round(duration_s / kDt));
  Reference ref;
  for (int k = 0; k < steps; ++k) {
    const double t = k * kDt;
    ref = reference_at(trajectory, t);
    x = quad.step(x, controller.command(x, ref, kDt), wind_n, kDt);
    out.finite = out.finite && x.p_n.allFinite();
    const double e = (x.p_n - reference_at(trajectory, t + kDt).p_n).norm();
    if (t >= score_from_s) {
      sq += e * e;
      ++n;
    }
    out.max_overshoot_m = std::max(out.max_overshoot_m, x.p_n.x() - ref.p_n.x());
  }
  out.final_error_m = (x.p_n - reference_at(trajectory, duration_s).p_n).norm();
  out.tracking_rms_m = n > 0 ? std::sqrt(sq / n) : 0.0;
  return out;
}

TEST(FlightController, HoverConvergesFromAnOffset) {
  QuadrotorState x;
  x.p_n = Vec3{1.0, -1.0, 0.5};
  const Flight f = fly(Hover{Vec3{0.0, 0.0, -2.0}, 0.5}, 10.0, 10.0, x);
  std::printf("hover: final error %.4f m\n", f.final_error_m);
  EXPECT_TRUE(f.finite);
  EXPECT_LT(f.final_error_m, 0.02);
}

TEST(FlightController, StepSettlesWithBoundedOvershoot) {
  const Flight f = fly(Step{Vec3::Zero(), Vec3{2.0, 0.0, 0.0}, 0.5}, 6.0, 6.0);
  std::printf("step: final error %.4f m, overshoot %.3f m\n", f.final_error_m, f.max_overshoot_m);
  EXPECT_LT(f.final_error_m, 0.01);
  EXPECT_LT(f.max_overshoot_m, 0.06);  // 3% of the 2 m step
}

TEST(FlightController, TracksCircleFigureEightAndWaypoints) {
  const Flight circle =
      fly(Circle{Vec3{0.0, 0.0, -2.0}, 2.0, 10.0}, 20.0, 10.0, QuadrotorState{.p_n = Vec3{2.0, 0.0, -2.0}});
  const Flight eight = fly(FigureEight{Vec3{0.0, 0.0, -2.0}, 3.0, 12.0}, 24.0, 12.0,
                           QuadrotorState{.p_n = Vec3{0.0, 0.0, -2.0}});
  const Flight route =
      fly(Waypoints{{Vec3::Zero(), Vec3{4.0, 0.0, -2.0}, Vec3{4.0, 4.0, -2.0}}, 2.0}, 10.0, 10.0);
  std::printf("circle RMS %.3f m, figure-eight RMS %.3f m, waypoints final %.3f m\n", circle.tracking_rms_m,
              eight.tracking_rms_m, route.final_error_m);
  EXPECT_LT(circle.tracking_rms_m, 0.06);
  EXPECT_LT(eight.tracking_rms_m, 0.07);
  EXPECT_LT(route.final_error_m, 0.03);
}

// A constant 4 m/s wind: the velocity integrator takes the drag out and the hover error
// returns to zero.
TEST(FlightController, IntegralActionRejectsConstantWind) {
  const Flight f = fly(Hover{Vec3{0.0, 0.0, -2.0}}, 15.0, 15.0, QuadrotorState{.p_n = Vec3{0.0, 0.0, -2.0}},
                       Vec3{4.0, 0.0, 0.0});
  std::printf("wind: final error %.4f m\n", f.final_error_m);
  EXPECT_LT(f.final_error_m, 0.005);
}

TEST(FlightController, MixerInvertsTheWrench) {
  const QuadrotorDynamics quad(quadrotor_450mm());
  const FlightController controller(quad);
  QuadrotorState x;
  const Vec3 torque{0.1, -0.2, 0.05};
  x.rotor_speed_radps = controller.mix(15.0, torque).cwiseSqrt();
  const Wrench w = quad.wrench(x, Vec3::Zero());
  EXPECT_NEAR(-w.force_b.z(), 15.0, 1e-9);
  EXPECT_LT((w.torque_b - torque).norm(), 1e-12);
}

TEST(FlightController, GivenARotorsEffectivenessWhenReallocatedThenTheWrenchIsTheOneAskedFor) {
  // GIVEN rotor 2 at 70% of its thrust and torque, and the controller told so
  const QuadrotorDynamics quad(quadrotor_450mm());
  FlightController controller(quad);
  QuadrotorState x;
  x.rotor_effectiveness = Vec4{1.0, 1.0, 0.7, 1.0};
  ASSERT_TRUE(controller.set_rotor_effectiveness(x.rotor_effectiveness));
  // WHEN it mixes a wrench
  const Vec3 torque{0.1, -0.2, 0.05};
  x.rotor_speed_radps = controller.mix(15.0, torque).cwiseSqrt();
  // THEN the damaged vehicle produces exactly that wrench
  const Wrench w = quad.wrench(x, Vec3::Zero());
  EXPECT_NEAR(-w.force_b.z(), 15.0, 1e-9);
  EXPECT_LT((w.torque_b - torque).norm(), 1e-12);
  // AND an effectiveness it cannot allocate around is refused, the mixer kept
  const Vec4 before = controller.mix(15.0, torque);
  EXPECT_FALSE(controller.set_rotor_effectiveness(Vec4{1.0, 0.0, 1.0, 1.0}));
  EXPECT_FALSE(controller.set_rotor_effectiveness(Vec4{1.0, NAN, 1.0, 1.0}));
  EXPECT_EQ(controller.mix(15.0, torque), before);
}

}  // namespace test_flight_controller
}  // namespace uavkf::sim
