// The error-state INS: its analytic Jacobians against central differences, NEES over 50
// Monte Carlo flights of the quadrotor simulator inside chi-square bounds, accuracy of the
// EKF and the UKF, a 10 s GNSS outage bridged on the IMU, baro and magnetometer, optical
// flow and range finder bridging a long outage, UWB indoors, zero-velocity updates, bad input.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "ins_flight.hpp"
#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/run_consistency.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {
namespace test_ins_ekf {

using namespace testing;

// A state away from every special case; the optional states too for InsMagWindState.
template <class S = InsState>
S some_state() {
  const Vec<3> p(1, 2, -3), v(0.5, -0.3, 0.1), bg(0.01, 0.02, -0.01), ba(0.1, -0.2, 0.05);
  const Quat q = so3::exp<double>(Vec<3>(0.2, -0.3, 1.0));
  if constexpr (kHasMagWind<S>)
    return S(p, v, q, bg, ba, Vec<1>(0.3), Vec<3>(0.2, 0.01, 0.4), Vec<3>(0.03, -0.02, 0.05),
             Vec<2>(3.0, -1.5));
  else
    return S(p, v, q, bg, ba, Vec<1>(0.3));
}

// Central differences of x ⊞ δ with 1e-6 steps: the truncation error is O(h²) ≈ 1e-12 times
// the third derivative, the rounding error ≈ 1e-16/1e-6 = 1e-10; 1e-8 separates a correct
// Jacobian from a wrong term by orders of magnitude (a missing term was 1e-3).
template <class S, class Hm>
void expect_jacobian(const Hm& h, const S& x, const char* what) {
  constexpr int N = kDof<S>;
  Mat<Hm::kDim, N> J;
  h(x, &J);
  for (int i = 0; i < N; ++i) {
    const Vec<N> d = Vec<N>::Unit(i) * 1e-6;
    const Vec<Hm::kDim> numeric = (h(boxplus(x, d)) - h(boxplus(x, Vec<N>(-d)))) / 2e-6;
    EXPECT_LT((numeric - J.col(i)).norm(), 1e-8) << what << " column " << i << " of " << N;
  }
}

// The mechanisation's F as a measurement model of its own: f(x) ⊟ f(x̂).
template <class S>
struct Transition {
  static constexpr int kDim = kDof<S>;
  BasicInsMechanisation<S> f;
  S fx;
  Vec<kDim> operator()(const S& x, Mat<kDim, kDim>* F = nullptr) const { return boxminus(f(x, 0.01, F), fx); }
};

// Every model written for both layouts, on both.
template <class S>
void expect_layout_jacobians() {
  const S x = some_state<S>();
  BasicInsMechanisation<S> f;
  f.delta_angle = Vec<3>(0.01, -0.02, 0.005);
  f.delta_velocity = Vec<3>(0.3, -0.1, -0.08);
  constexpr int N = kDof<S>;
  Mat<N, N> F;
  const Transition<S> transition{f, f(x, 0.01)};
  expect_jacobian(transition, x, "F");
  // The biases and the optional states random-walk: F's rows from kDynamicDof on are the
  // identity's, which the structured covariance step relies on.
  f(x, 0.01, &F);
  constexpr int D = BasicInsMechanisation<S>::kDynamicDof;
  EXPECT_TRUE((F.template bottomRows<N - D>() == Mat<N, N>::Identity().template bottomRows<N - D>()));
  expect_jacobian(GnssPosition{Vec<3>(0.1, -0.05, 0.2)}, x, "GNSS position");
  expect_jacobian(GnssVelocity{Vec<3>(0.1, -0.05, 0.2), Vec<3>(0.3, 0.2, -0.5)}, x, "GNSS velocity");
  expect_jacobian(BaroHeight{}, x, "baro");
  expect_jacobian(RangeToGround{0.5}, x, "range finder");  // ground 3.5 m below the state's p_z = −3
  expect_jacobian(OpticalFlowRate{0.5}, x, "optical flow");
  expect_jacobian(UwbRange{Vec<3>(4.0, -3.0, -0.5), Vec<3>(0.05, 0.02, -0.1)}, x, "UWB range");
  expect_jacobian(ZeroVelocity{}, x, "zero velocity");
}

TEST(InsModels, AnalyticJacobiansMatchNumericOnes) { expect_layout_jacobians<InsState>(); }

TEST(InsModels, AnalyticJacobiansMatchNumericOnesWithMagneticFieldAndWindStates) {
  expect_layout_jacobians<InsMagWindState>();
  const InsMagWindState x = some_state<InsMagWindState>();
  expect_jacobian(MagneticField{}, x, "three-axis magnetometer");
  expect_jacobian(MultirotorDrag{0.17}, x, "multirotor drag");
}

// The structured covariance step (F's identity rows skipped) against the dense F P Fᵀ + Q on
// random symmetric positive definite P: the same sums without the zero terms, so equal to
// rounding (1e-14 relative; measured 5e-16), P Fᵀ for the smoother too.
TEST(InsModels, StructuredCovarianceStepEqualsTheDenseOne) {
  InsMechanisation f;
  f.delta_angle = Vec<3>(0.01, -0.02, 0.005);
  f.delta_velocity = Vec<3>(0.3, -0.1, -0.08);
  const InsState x = some_state();
  Mat<kInsDof, kInsDof> F;
  f(x, 0.01, &F);
  for (int trial = 0; trial < 20; ++trial) {
    const Mat<kInsDof, kInsDof> A = Mat<kInsDof, kInsDof>::Random();
    const Mat<kInsDof, kInsDof> P = A * A.transpose() + Mat<kInsDof, kInsDof>::Identity();
    Gaussian<InsState> dense{x, P}, structured{x, P};
    Mat<kInsDof, kInsDof> C_dense, C_structured;
    ASSERT_EQ(commit_jacobian_prediction(dense, x, F, f.Q(0.01), &C_dense), Status::Accepted);
    ASSERT_EQ(
        commit_jacobian_prediction<InsMechanisation::kDynamicDof>(structured, x, F, f.Q(0.01), &C_structured),
        Status::Accepted);
    EXPECT_LT((dense.cov - structured.cov).cwiseAbs().maxCoeff(), 1e-14 * dense.cov.cwiseAbs().maxCoeff());
    EXPECT_LT((C_dense - C_structured).cwiseAbs().maxCoeff(), 1e-14 * C_dense.cwiseAbs().maxCoeff());
  }
}

// 30 flights × 20 s (figure-eight in a 3 m/s wind, the simulator's MEMS IMU with turn-on
// biases, scale and misalignment errors the filter does not model, GNSS 5 Hz, baro, mag):
// the Monte Carlo mean NEES of position, velocity and attitude (9 dof) after 5 s lies inside
// the two-sided 99% interval of χ²(9·30)/30 = [7.13, 11.12] at ≥ 65% of the steps (measured
// 83%: every flight flies the same figure-eight, so the mean NEES swings with the manoeuvre's
// phase — linearisation and the unmodelled scale errors — rather than scattering as
// independent draws would), and its average over the steps is within ±10% of 9 (measured
// 9.20): the margin in the default noise densities covers the IMU errors the filter does
// not model.
TEST(InsEkf, NeesInsideChiSquareBoundsOverThirtyFlights) {
  constexpr int kRuns = 30;
  eval::MonteCarloAverage nees;
  std::vector<double> t;
  for (int r = 0; r < kRuns; ++r) {
    const Flight f = fly(figure_eight(100 + r, 20.0));
    nees.add_run(f.nees);  // every flight has the same truth times
    t = f.t;
  }
  const auto from = std::find_if(t.begin(), t.end(), [](double t_s) { return t_s >= 5.0; });
  const eval::AverageConsistency c = nees.check(0.99, 9, static_cast<std::size_t>(from - t.begin()));
  std::printf("INS NEES (9 dof) over %d flights: mean %.2f, %d of %d steps inside [%.2f, %.2f]\n", kRuns,
              c.mean, c.inside, c.steps, c.interval.lower, c.interval.upper);
  EXPECT_GE(c.inside, 0.65 * c.steps);
  EXPECT_NEAR(c.mean / 9.0, 1.0, 0.1);
}

// One 60 s flight: position RMSE below the GNSS's 0.5 m horizontal σ (measured 0.16 m),
// velocity below its 0.1 m/s (0.05), attitude below 1° (0.75°).
TEST(InsEkf, AccurateInASimulatedFlight) {
  const Rmse e = rmse(fly(figure_eight(1, 60.0)), 10.0);
  std::printf("INS EKF RMSE: position %.3f m, velocity %.3f m/s, attitude %.3f deg\n", e.position_m,
              e.velocity_mps, e.attitude_deg);
  EXPECT_LT(e.position_m, 0.5);
  EXPECT_LT(e.velocity_mps, 0.1);
  EXPECT_LT(e.attitude_deg, 1.0);
}

// The UKF on the same models and flight: the same bounds (the models are smooth at these
// rates, so the sigma points agree with the linearisation to well inside them).
TEST(InsUkf, AccurateInASimulatedFlight) {
  const Rmse e = rmse(fly<InsUkf>(figure_eight(1, 30.0)), 10.0);
  std::printf("INS UKF RMSE: position %.3f m, velocity %.3f m/s, attitude %.3f deg\n", e.position_m,
              e.velocity_mps, e.attitude_deg);
  EXPECT_LT(e.position_m, 0.5);
  EXPECT_LT(e.velocity_mps, 0.1);
  EXPECT_LT(e.attitude_deg, 1.0);
}

// GIVEN a flight that loses GNSS for 10 s at 30 s
// WHEN the INS dead-reckons on the IMU (baro holding height, mag holding heading)
// THEN the position error grows but stays below 2 m at the end of the outage (measured 0.65 m)
// AND the first fixes after it are accepted (the gate reopens) and the error is back below
// 0.5 m within 2 s.
TEST(InsEkf, GnssOutageBridged) {
  sim::SimulationConfig c = figure_eight(1, 45.0);
  c.sensor_faults.push_back({.channel = sim::SensorChannel::Gnss,
                             .kind = sim::SensorFaultKind::Dropout,
                             .start_s = 30.0,
                             .end_s = 40.0});
  const Flight f = fly(c);
  double at_end = 0.0, after = 0.0;
  for (std::size_t k = 0; k < f.t.size(); ++k) {
    const double e = f.error[k].head<3>().norm();
    if (f.t[k] >= 30.0 && f.t[k] < 40.0) at_end = e;
    if (f.t[k] >= 42.0) after = std::max(after, e);
    if (f.t[k] >= 30.0 && f.t[k] < 40.2 && std::fmod(f.t[k], 2.0) < 0.005)
      std::printf("outage: t %.1f s, position error %.2f m\n", f.t[k], e);
  }
  EXPECT_LT(at_end, 2.0);
  EXPECT_GT(at_end, 0.2);  // it is dead reckoning: the error does grow
  EXPECT_LT(after, 0.5);
}

// GIVEN the figure-eight 2 m above flat ground losing GNSS for 60 s (5-65 s, before the
//       biases have settled)
// WHEN the INS fuses the range finder and optical flow (20 Hz, 0.05 rad/s) besides baro and mag
// THEN the horizontal velocity stays observed: its RMSE in the outage stays below 0.15 m/s
//      (measured 0.037) against 1.29 m/s for the IMU-only dead reckoning of the same flight,
//      and the position RMSE in the outage is under a third of the IMU-only one.
TEST(InsEkf, OpticalFlowAndRangeFinderBridgeALongOutage) {
  sim::SimulationConfig c = figure_eight(3, 70.0);
  c.sensor_faults.push_back({.channel = sim::SensorChannel::Gnss,
                             .kind = sim::SensorFaultKind::Dropout,
                             .start_s = 5.0,
                             .end_s = 65.0});
  c.flow.enabled = c.range.enabled = true;
  const Rmse flow = rmse(fly(c), 5.0, 65.0);
  c.flow.enabled = c.range.enabled = false;
  const Rmse imu_only = rmse(fly(c), 5.0, 65.0);
  std::printf(
      "60 s outage: RMSE with flow + range: position %.2f m, velocity %.3f m/s; IMU only: %.2f m, %.3f m/s\n",
      flow.position_m, flow.velocity_mps, imu_only.position_m, imu_only.velocity_mps);
  EXPECT_LT(flow.velocity_mps, 0.15);
  EXPECT_LT(flow.velocity_mps, imu_only.velocity_mps / 5.0);
  EXPECT_LT(flow.position_m, imu_only.position_m / 3.0);
}

// GIVEN the indoor circle among four UWB anchors (no GNSS, the room's layout as in
// scenarios/indoor_uwb.toml, line-of-sight ranges σ = 0.1 m at 20 Hz)
// WHEN the INS fuses the ranges with baro and mag, starting 2 m (σ) from the truth
// THEN the position RMSE after 10 s is below 0.15 m (measured 0.073 m) and the NEES of the
//      9 navigation states averages below 2·9 (one flight: a loose consistency check).
TEST(InsEkf, UwbRangesPositionIndoors) {
  sim::SimulationConfig c;
  c.trajectory = sim::Circle{Vec<3>{0.0, 0.0, -1.5}, 1.5, 12.0};
  c.initial.p_n = Vec<3>{1.5, 0.0, -1.5};
  c.duration_s = 40.0;
  c.seed = 6;
  c.flow.enabled = c.range.enabled = false;
  c.sensor_faults.push_back({.channel = sim::SensorChannel::Gnss, .kind = sim::SensorFaultKind::Dropout});
  c.uwb.enabled = true;
  c.uwb.anchors = {{0, {4, 4, -0.2}}, {1, {-4, 4, -2.8}}, {2, {-4, -4, -0.2}}, {3, {4, -4, -2.8}}};
  const Flight f = fly(c);
  const Rmse e = rmse(f, 10.0);
  eval::RunConsistency consistency(9);
  for (std::size_t k = 0; k < f.t.size(); ++k)
    if (f.t[k] >= 10.0) consistency.add_nees(f.nees[k]);
  std::printf("UWB indoors: position RMSE %.3f m, velocity %.3f m/s, mean NEES %.2f\n", e.position_m,
              e.velocity_mps, consistency.mean_nees());
  EXPECT_LT(e.position_m, 0.15);
  EXPECT_EQ(consistency.covariance_failures(), 0);
  EXPECT_LT(consistency.mean_nees(), 18.0);
}

// An IMU at rest, level, for `seconds` at 200 Hz; from the second sample on its
// accelerometer has a bias of `bias` m/s² along x (after levelling: a bias that appears).
std::vector<ImuSample> at_rest(double seconds, double bias = 0.0) {
  std::vector<ImuSample> imu;
  const double dt = 0.005;
  for (int k = 0; k * dt < seconds; ++k) {
    const Vec<3> f(k == 0 ? 0.0 : bias, 0.0, -9.80665);
    imu.push_back({.t_s = k * dt,
                   .dt_s = dt,
                   .gyro_radps = Vec<3>::Zero(),
                   .accel_mps2 = f,
                   .delta_angle_rad = Vec<3>::Zero(),
                   .delta_velocity_mps = f * dt});
  }
  return imu;
}

// GIVEN an IMU at rest for 60 s without any aiding whose accelerometer bias jumps by
// 0.02 m/s² after levelling (the filter believes its bias to 1e-4 m/s²)
// WHEN zero-velocity updates are fused every sample
// THEN the velocity stays at zero (below 0.01 m/s) and the horizontal position below 0.05 m,
//      while the free INS drifts by ½·b·t² ≈ 36 m — the ZUPT's whole point for a vehicle
//      waiting on the ground.
TEST(InsEkf, ZeroVelocityUpdatesStopTheDriftAtRest) {
  const std::vector<ImuSample> imu = at_rest(60.0, 0.02);
  InsParams p;
  p.initial_accel_bias_sigma_mps2 = 1e-4;  // the bias is not observable without aiding: keep it out
  InsEkf zupt(p), free(p);
  const Vec<3> mag(0.2, 0.0, 0.4);
  ASSERT_EQ(zupt.initialise(imu[0], &mag, Vec<3>::Zero(), 1.0), Status::Accepted);
  ASSERT_EQ(free.initialise(imu[0], &mag, Vec<3>::Zero(), 1.0), Status::Accepted);
  for (std::size_t k = 1; k < imu.size(); ++k) {
    ASSERT_EQ(zupt.predict(imu[k]), Status::Accepted);
    ASSERT_EQ(zupt.fuse(ZeroVelocityTag{}).status, Status::Accepted);
    ASSERT_EQ(free.predict(imu[k]), Status::Accepted);
  }
  const double free_drift = free.belief().mean.get<kPos>().head<2>().norm();
  std::printf("at rest 60 s: ZUPT position %.4f m, velocity %.5f m/s; free INS drifted %.1f m\n",
              zupt.belief().mean.get<kPos>().head<2>().norm(), zupt.belief().mean.get<kVel>().norm(),
              free_drift);
  EXPECT_LT(zupt.belief().mean.get<kVel>().norm(), 0.01);
  EXPECT_LT(zupt.belief().mean.get<kPos>().head<2>().norm(), 0.05);
  EXPECT_GT(free_drift, 30.0);
}

// Bad or unusable aiding samples leave the belief untouched, each with its status.
TEST(InsEkf, UnusableAidingSamplesLeaveTheBeliefUntouched) {
  const std::vector<ImuSample> imu = at_rest(1.0);
  InsEkf ins;
  const Vec<3> mag(0.2, 0.0, 0.4);
  ASSERT_EQ(ins.initialise(imu[0], &mag, Vec<3>(0.0, 0.0, -2.0), 1.0), Status::Accepted);
  const InsEkf::Belief before = ins.belief();
  auto untouched = [&] {
    EXPECT_TRUE(ins.belief().cov == before.cov);
    EXPECT_TRUE(ins.belief().mean.get<kPos>() == before.mean.get<kPos>());
  };
  EXPECT_EQ(ins.fuse(RangeSample{0.0, 0.0, NAN}).status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(RangeSample{0.0, 0.0, 280.0}).status,
            Status::OutsideValidity);  // beyond RangeParams::max_m
  EXPECT_EQ(ins.fuse(RangeSample{0.0, 0.0, 0.02}).status,
            Status::OutsideValidity);  // below RangeParams::min_m
  const FlowSample flow{.t_s = 0.0,
                        .t_received_s = 0.0,
                        .dt_s = 0.05,
                        .flow_rad = Vec<2>(0.01, 0.0),
                        .gyro_rad = Vec<3>::Zero(),
                        .quality = 1.0};
  EXPECT_EQ(ins.fuse(flow).status, Status::OutsideValidity);  // no ground reference yet
  FlowSample bad = flow;
  bad.flow_rad.x() = INFINITY;
  EXPECT_EQ(ins.fuse(bad).status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(UwbAnchoredRange{{0.0, 0.0, 0, NAN}, Vec<3>(1, 2, 3)}).status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(UwbAnchoredRange{{0.0, 0.0, 0, 3.0}, Vec<3>(NAN, 2, 3)}).status, Status::InvalidInput);
  // Position and velocity are judged apart: each part with NaN is refused.
  GnssSample g{.t_s = 0.0,
               .t_received_s = 0.0,
               .p_n = Vec<3>(NAN, 0, 0),
               .v_n = Vec<3>(0, INFINITY, 0),
               .horizontal_accuracy_m = 1.0,
               .vertical_accuracy_m = 1.0,
               .speed_accuracy_mps = 0.1};
  EXPECT_EQ(ins.fuse(g).position.status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(g).velocity.status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(BaroSample{0.0, 0.0, NAN}).status, Status::InvalidInput);
  EXPECT_EQ(ins.fuse(MagSample{0.0, 0.0, Vec<3>(NAN, 0, 0)}).status, Status::InvalidInput);
  untouched();
  // The first usable range places the ground under the estimate without moving it.
  EXPECT_EQ(ins.fuse(RangeSample{0.0, 0.0, 2.0}).status, Status::Accepted);
  ASSERT_TRUE(ins.ground_down_m());
  EXPECT_NEAR(*ins.ground_down_m(), 0.0, 1e-9);  // level, 2 m above p_z = −2
  untouched();
}

// GIVEN an INS whose range finder has placed the ground
// WHEN its whole state is set into a fresh INS and both fuse the same samples at rest
// THEN the two beliefs are the same bit for bit (the ground plane, the gates' counters and
//      the belief all travel in the state).
TEST(InsEkf, TheWholeEstimatorStateIsReadAndSetAtOnce) {
  const std::vector<ImuSample> imu = at_rest(2.0);
  const Vec<3> mag(0.2, 0.0, 0.4);
  InsEkf a;
  ASSERT_EQ(a.initialise(imu[0], &mag, Vec<3>(0.0, 0.0, -2.0), 1.0), Status::Accepted);
  ASSERT_EQ(a.fuse(RangeSample{0.0, 0.0, 2.0}).status, Status::Accepted);  // places the ground
  InsEkf b;
  b.set_state(a.state());
  ASSERT_TRUE(b.ground_down_m());
  for (std::size_t k = 1; k < imu.size(); ++k)
    for (InsEkf* f : {&a, &b}) {
      ASSERT_EQ(f->predict(imu[k]), Status::Accepted);
      f->fuse(RangeSample{imu[k].t_s, imu[k].t_s, 2.01});
      f->fuse(BaroSample{imu[k].t_s, imu[k].t_s, 2.0});
    }
  EXPECT_TRUE(a.belief().cov == b.belief().cov);
  EXPECT_TRUE(a.belief().mean.get<kPos>() == b.belief().mean.get<kPos>());
}

// GIVEN two INS filters, one with the barometer's row ungated (Standard)
// WHEN both fuse a reading 50 m off
// THEN the default gate (5σ) rejects it and the ungated row fuses it.
TEST(InsEkf, EachRowTakesThePolicyTheUserChooses) {
  const std::vector<ImuSample> imu = at_rest(0.1);
  const Vec<3> mag(0.2, 0.0, 0.4);
  InsEkf gated, ungated;
  set_policy(ungated.source<BaroAid>(), Standard{});
  for (InsEkf* f : {&gated, &ungated})
    ASSERT_EQ(f->initialise(imu[0], &mag, Vec<3>::Zero(), 1.0), Status::Accepted);
  const AidingReport<1> g = gated.fuse(BaroSample{0.0, 0.0, 50.0}),
                        u = ungated.fuse(BaroSample{0.0, 0.0, 50.0});
  EXPECT_EQ(g.status, Status::GatedOut);
  EXPECT_GT(g.test_ratio(0), 1.0);
  EXPECT_EQ(u.status, Status::Accepted);
  EXPECT_TRUE(std::isnan(u.test_ratio(0)));  // no gate
}

}  // namespace test_ins_ekf
}  // namespace uavkf::nav
