// The INS with PX4 EKF2's optional states (InsMagWindEkf / InsMagWindUkf): the three-axis
// magnetometer learning a hard-iron bias the heading-only fusion cannot, and the wind
// learned from the multirotor's drag, on the quadrotor simulator with truth.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "ins_flight.hpp"

namespace uavkf::nav {
namespace test_ins_mag_wind {

using namespace testing;

// A 20 s-lap circle of 5 m radius facing forward in a 3 m/s north wind: the body axes turn
// once per lap, which is what tells a wind (fixed in NED) from an accelerometer bias (fixed
// in the body) — with the yaw held they enter the drag alike.
sim::SimulationConfig circling_in_wind(std::uint64_t seed, double duration_s) {
  sim::SimulationConfig c = figure_eight(seed, duration_s);
  c.trajectory = sim::Circle{Vec<3>{0.0, 0.0, -2.0}, 5.0, 20.0, true};
  const sim::Reference start = sim::reference_at(c.trajectory, 0.0);
  c.initial.p_n = start.p_n;
  c.initial.v_n = start.v_n;
  c.initial.q_nb = Eigen::Quaterniond(Eigen::AngleAxisd(start.yaw_rad, Vec<3>::UnitZ()));
  return c;
}

sim::SimulationConfig hard_iron_flight(double duration_s) {
  sim::SimulationConfig c = circling_in_wind(7, duration_s);
  c.mag.hard_iron_gauss =
      Vec<3>(0.04, -0.03, 0.05);  // uncalibrated: 0.05 gauss ≈ 14° of the 0.2-gauss horizontal field
  return c;
}

// GIVEN a magnetometer with a hard-iron bias of 0.07 gauss (0.05 of it horizontal: heading
//       errors up to 14° when read as heading), the 60 s circle
// WHEN the 24-state INS fuses the three-axis field and the 16-state INS the heading
// THEN the 24-state INS learns the horizontal bias to 0.01 gauss (measured 0.004) and its
//      attitude RMSE after 20 s stays below 0.5° (0.27°), while the heading-only INS, which
//      cannot tell the bias from its heading, is off by several degrees (6.6°).
//      The vertical bias is not observable with the body's z axis always near the Earth's
//      (only yaw turns): the filter must say so — its error stays inside 3σ (measured 0.029
//      gauss at σ 0.030: the field's dip and the bias share it).
TEST(InsMagWindEkf, ThreeAxisMagnetometerLearnsTheHardIronBias) {
  const sim::SimulationConfig c = hard_iron_flight(60.0);
  Vec<3> error = Vec<3>::Zero(), sigma = Vec<3>::Zero();
  const Rmse three_axis =
      rmse(fly<InsMagWindEkf>(c, {}, NoHook{},
                              [&](const InsMagWindEkf& ins, const TruthSample&) {
                                error = ins.belief().mean.get<kBodyField>() - c.mag.hard_iron_gauss;
                                sigma = ins.belief().cov.diagonal().segment<3>(kBodyField.offset).cwiseSqrt();
                              }),
           20.0);
  const Rmse heading_only = rmse(fly<InsEkf>(c), 20.0);
  std::printf(
      "hard iron: bias error at the end %.4f %.4f %.4f gauss (σ %.4f %.4f %.4f); attitude RMSE %.2f deg "
      "(3-axis) vs %.2f deg (heading)\n",
      error.x(), error.y(), error.z(), sigma.x(), sigma.y(), sigma.z(), three_axis.attitude_deg,
      heading_only.attitude_deg);
  EXPECT_LT(error.head<2>().norm(), 0.01);
  EXPECT_LT(std::abs(error.z()), 3.0 * sigma.z());
  EXPECT_LT(three_axis.attitude_deg, 0.5);
  EXPECT_GT(heading_only.attitude_deg, 5.0 * three_axis.attitude_deg);
}

struct WindTrack {
  double sum_sq = 0.0, nees = 0.0;
  int n = 0;
  double rms() const { return std::sqrt(sum_sq / n); }
};

// Fuses the drag every 10th IMU sample (25 Hz) and tracks the wind error after from_s.
template <class Ins>
WindTrack fly_in_wind(const sim::SimulationConfig& c, double from_s, InsParams p = {}) {
  InsAids aids;
  aids.get<DragAid>().params.drag_per_s = sim::QuadrotorDynamics(c.vehicle).momentum_drag_per_s();
  WindTrack w;
  int k = 0;
  fly<Ins>(
      c, p,
      [&](Ins& ins, const ImuSample& imu) {
        if (++k % 10 == 0) ins.fuse(DragSample{imu});
      },
      [&](const Ins& ins, const TruthSample& truth) {
        if (truth.t_s < from_s) return;
        const Vec<2> e = ins.belief().mean.template get<kWind>() - truth.wind_n.head<2>();
        w.sum_sq += e.squaredNorm();
        w.nees += e.dot(ins.belief().cov.template block<2, 2>(kWind.offset, kWind.offset).ldlt().solve(e));
        ++w.n;
      },
      aids);
  return w;
}

// GIVEN the circle in a 3 m/s north wind, no airspeed sensor
// WHEN the 24-state INS fuses the rotor-plane specific force as drag (μ the vehicle's)
// THEN the horizontal wind is known to 0.1 m/s RMS after 20 s (measured 0.039 m/s), its
//      error well inside its covariance (mean NEES of 2 dof 0.04: the default drag σ and
//      wind random walk are for real vehicles, whose vibration and gusts the simulator's
//      steady wind lacks).
// AND flown with the yaw held (the figure-eight, the same wind) the wind and the horizontal
//     accelerometer bias are not told apart: several times the error (measured 0.76 m/s).
TEST(InsMagWindEkf, WindFromMultirotorDrag) {
  const WindTrack w = fly_in_wind<InsMagWindEkf>(circling_in_wind(11, 60.0), 20.0);
  const WindTrack held = fly_in_wind<InsMagWindEkf>(figure_eight(11, 60.0), 20.0);
  std::printf("wind from drag (EKF): RMSE %.3f m/s, mean NEES %.2f (2 dof); yaw held: %.3f m/s\n", w.rms(),
              w.nees / w.n, held.rms());
  EXPECT_LT(w.rms(), 0.1);
  EXPECT_LT(w.nees / w.n, 2.0);
  EXPECT_GT(held.rms(), 3.0 * w.rms());
}

// GIVEN the same circle in light Dryden turbulence (W20 = 3 m/s: σ ≈ 0.6 m/s horizontally,
//       correlated over about L/V ≈ 8 s, i.e. a random walk of √(2σ²/τ) ≈ 0.3 m/s/√s)
// WHEN the wind random walk is set to that
// THEN the wind is tracked to 0.6 m/s RMS (measured 0.45) and the mean NEES of 2 dof over
//      the flight lies below 4 (measured 1.61).
TEST(InsMagWindEkf, WindInTurbulence) {
  sim::SimulationConfig c = circling_in_wind(12, 60.0);
  c.wind.turbulence.wind_speed_20ft_mps = 3.0;  // light turbulence (MIL-HDBK-1797)
  InsParams p;
  p.wind_random_walk = 0.3;
  const WindTrack w = fly_in_wind<InsMagWindEkf>(c, 20.0, p);
  std::printf("wind in turbulence (EKF): RMSE %.3f m/s, mean NEES %.2f (2 dof)\n", w.rms(), w.nees / w.n);
  EXPECT_LT(w.rms(), 0.6);
  EXPECT_LT(w.nees / w.n, 4.0);
}

// The UKF on the same 24-state models: the same wind bounds on a shorter flight (measured
// 0.037 m/s, NEES 0.03).
TEST(InsMagWindUkf, WindFromMultirotorDrag) {
  const WindTrack w = fly_in_wind<InsMagWindUkf>(circling_in_wind(11, 30.0), 20.0);
  std::printf("wind from drag (UKF): RMSE %.3f m/s, mean NEES %.2f (2 dof)\n", w.rms(), w.nees / w.n);
  EXPECT_LT(w.rms(), 0.1);
  EXPECT_LT(w.nees / w.n, 2.0);
}

}  // namespace test_ins_mag_wind
}  // namespace uavkf::nav
