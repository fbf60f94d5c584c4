// Quadrotor parameters by joint state–parameter estimation (sysid/quadrotor_identification.hpp)
// on simulated flights whose vehicle preset is the truth: a 60 s excitation flight identifies
// every parameter; a hover does not identify the drag or the inertias, and the covariance
// says so.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

#include "scenario/simulated_quadrotor.hpp"
#include "uavkf/sim/simulator.hpp"
#include "uavkf/sysid/quadrotor_identification.hpp"

namespace uavkf::sysid {
namespace test_quadrotor_identification {

// A 60 s flight of the 450 mm quadrotor, no wind (the drag is against the air, and the
// estimator has no wind state), truth (the mocap attitude) and motors logged at every control step,
// a calibrated IMU (no scale-factor errors or misalignments; noise and biases kept).
sim::SimulationConfig flight(const sim::Trajectory& trajectory, std::uint64_t seed) {
  sim::SimulationConfig c;
  c.trajectory = trajectory;
  c.initial.p_n = sim::reference_at(trajectory, 0.0).p_n;  // on the reference, as a scenario starts
  c.duration_s = 60.0;
  c.truth_rate_hz = 1000.0;
  c.seed = seed;
  for (sim::InertialSensorParams* s : {&c.imu.gyro, &c.imu.accel}) {
    s->scale_factor.setZero();
    s->misalignment_rad.setZero();
  }
  return c;
}

// The excitation: a figure-eight with vertical and yaw oscillations (every axis moves).
const sim::Trajectory kExcitation = sim::FigureEight{Vec<3>(0, 0, -5), 6.0, 10.0, 2.5, 6.0, 0.8, 4.0};

// What is known of the simulated vehicle (and when its log stamps its samples), and the truth.
using scenario::quadrotor_knowns;
using scenario::quadrotor_truth;

void print(const Identification& id, const std::array<double, 10>& truth) {
  std::printf("%s: %.2f s\n", id.method.c_str(), id.cost_s);
  for (std::size_t i = 0; i < id.parameters.size(); ++i) {
    const IdentifiedParameter& p = id.parameters[i];
    std::printf("  %-20s %.5g ± %.2g (truth %.5g, %+.1f%%, %.1fσ)\n", p.name.c_str(), p.estimate, p.sigma,
                truth[i], 100.0 * (p.estimate / truth[i] - 1.0), (p.estimate - truth[i]) / p.sigma);
  }
}

// The priors (QuadrotorPrior's defaults) are 9–52% off (k_T −18%, k_Q −33%, D_xy +50%, D_z −33%,
// k_rd −40%, J_x +38%, J_y −31%, J_z −9%, τ_m +52%) but for the mass, weighed to 2%.
// Measured, seed 1: EKF and IEKF every parameter within 0.7% and 0.7σ (the in-plane drag pair
// D_xy, k_rd, the least separable: both multiply the in-plane velocity, k_rd through Σw).
TEST(QuadrotorIdentification, ExcitationFlightFindsEveryParameterWithin5PercentAnd3Sigma) {
  const sim::SimulationConfig c = flight(kExcitation, 1);
  const FlightLog log = sim::simulate(c);
  const auto truth = quadrotor_truth(c.vehicle);
  // The controller flies it (a harder excitation, ±3 m every 5 s with the yaw, loses the
  // vehicle, which then falls at 50 m/s; this one lags its reference by up to 3.2 m).
  double tracking_error = 0.0;
  for (const TruthSample& s : log.truth)
    tracking_error = std::max(tracking_error, (s.p_n - sim::reference_at(kExcitation, s.t_s).p_n).norm());
  ASSERT_LT(tracking_error, 5.0);
  for (const QuadrotorMethod m : {QuadrotorMethod::Ekf, QuadrotorMethod::Iekf}) {
    std::size_t refused = 0;
    const Identification id = identify_quadrotor(log, quadrotor_knowns(c), {}, {}, {.method = m}, &refused);
    print(id, truth);
    EXPECT_EQ(refused, 0u);
    for (std::size_t i = 0; i < id.parameters.size(); ++i) {
      EXPECT_NEAR(id.parameters[i].estimate / truth[i], 1.0, 0.05)
          << id.method << " " << id.parameters[i].name;
      EXPECT_LE(std::abs(id.parameters[i].estimate - truth[i]), 3.0 * id.parameters[i].sigma)
          << id.method << " " << id.parameters[i].name;
    }
  }
}

// Hover (from the hover point), 30 s: hardly any velocity or angular acceleration, so the
// in-plane drag, the inertias and the motor time constant keep most of their prior σ (measured:
// 0.58–1.00 of it) and their estimates wander within it (J_x +61%: "not identified", not a
// wrong answer). Identified: the thrust coefficient (hover thrust = weight, the mass weighed;
// −0.0%) and the torque coefficient (the power channel). The vertical drag is where the
// covariance overstates what a hover tells: σ falls to 0.30 of the prior's, the estimate is
// −53% (5.4σ) — the controller's millimetre-per-second vertical corrections are too small
// against the accelerometer bias it shares the axis with.
TEST(QuadrotorIdentification, HoverCannotIdentifyTheDragOrTheInertiasAndTheCovarianceSaysSo) {
  sim::SimulationConfig c = flight(sim::Hover{Vec<3>(0, 0, -5)}, 2);
  c.duration_s = 30.0;  // a hover's information does not grow with its length where it matters
  const FlightLog log = sim::simulate(c);
  const auto truth = quadrotor_truth(c.vehicle);
  const QuadrotorPrior prior;
  const double prior_log_sigma[] = {prior.mass_kg.log_sigma,
                                    prior.thrust_coefficient.log_sigma,
                                    prior.torque_coefficient.log_sigma,
                                    prior.drag_xy_nspm.log_sigma,
                                    prior.drag_z_nspm.log_sigma,
                                    prior.rotor_drag_nspmrad.log_sigma,
                                    prior.inertia_x_kgm2.log_sigma,
                                    prior.inertia_y_kgm2.log_sigma,
                                    prior.inertia_z_kgm2.log_sigma,
                                    prior.motor_time_constant_s.log_sigma};
  const Identification id = identify_quadrotor(log, quadrotor_knowns(c), prior, {}, {});
  print(id, truth);
  for (std::size_t i = 0; i < id.parameters.size(); ++i) {
    const IdentifiedParameter& p = id.parameters[i];
    // posterior / prior σ of ln θ, or of θ in units of its prior median for the linear pair
    const bool linear = p.name == "drag_xy" || p.name == "rotor_drag";
    const double median = p.name == "drag_xy" ? prior.drag_xy_nspm.median : prior.rotor_drag_nspmrad.median;
    const double shrink = (linear ? p.sigma / median : p.sigma / p.estimate) / prior_log_sigma[i];
    std::printf("  %-20s posterior/prior sigma %.3f\n", p.name.c_str(), shrink);
    if (p.name == "drag_xy" || p.name == "rotor_drag" || p.name.starts_with("J_"))
      EXPECT_GT(shrink, 0.3) << p.name << ": a hover cannot have identified it";
    if (p.name == "k_T" || p.name == "k_Q") {
      EXPECT_LT(shrink, 0.1) << p.name;
      EXPECT_NEAR(p.estimate / truth[i], 1.0, 0.05) << p.name;
    }
  }
}

TEST(QuadrotorIdentification, BadSamplesAreRefusedAndAnIncompleteLogIsAnError) {
  sim::SimulationConfig c = flight(kExcitation, 3);
  c.duration_s = 2.0;
  FlightLog log = sim::simulate(c);
  log.imu[100].accel_mps2.x() = std::numeric_limits<double>::quiet_NaN();
  log.gnss[3].v_n.z() = std::numeric_limits<double>::infinity();
  std::size_t refused = 0;
  const Identification id = identify_quadrotor(log, quadrotor_knowns(c), {}, {}, {}, &refused);
  EXPECT_EQ(refused, 2u);
  for (const IdentifiedParameter& p : id.parameters)
    EXPECT_TRUE(std::isfinite(p.estimate) && std::isfinite(p.sigma));
  FlightLog no_motors = log;
  no_motors.motors.clear();
  EXPECT_THROW(identify_quadrotor(no_motors, quadrotor_knowns(c), {}, {}, {}), std::invalid_argument);
  QuadrotorPrior bad;
  bad.inertia_z_kgm2.median = 0.0;
  EXPECT_THROW(identify_quadrotor(log, quadrotor_knowns(c), bad, {}, {}), std::invalid_argument);
}

}  // namespace test_quadrotor_identification
}  // namespace uavkf::sysid
