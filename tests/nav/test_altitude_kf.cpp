// The range-finder + accelerometer altitude KF (nav/altitude_kf.hpp, the survey's ref. [24]):
// its input convention and tilt conversion in closed form, its steady state against the
// discrete algebraic Riccati equation solved independently, accuracy and NEES over Monte
// Carlo flights of the quadrotor simulator, spikes / out-of-range readings / dropouts from the
// simulator's faults, bad input, no heap (in the allocation binary: tests/support/counting_allocator.hpp),
// and NIS statistics on PX4's real replay flight.
#include "support/counting_allocator.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "uavkf/core/chi_square.hpp"
#include "uavkf/io/px4_replay_csv.hpp"
#include "uavkf/nav/altitude_kf.hpp"
#include "uavkf/nav/mahony.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {
namespace test_altitude_kf {

using Quat = Eigen::Quaterniond;
constexpr double kG = 9.80665;

Quat roll(double rad) { return Quat(Eigen::AngleAxisd(rad, Vec<3>::UnitX())); }

// ---------------------------------------------------------------------------------------------
// Closed form

// GIVEN a vehicle climbing at a constant 1 m/s² (specific force (0, 0, −(g + 1)) in the body,
// level or rolled 0.4 rad with the force rotated with it) and noise-free, exact inputs,
// WHEN it is predicted over 1 s in 250 steps, THEN h = ½ a t² = 0.5 m and ḣ = a t = 1 m/s:
// the input convention (1) and the mean term B u of (2), exact for constant acceleration
// (the only error is rounding over 250 steps).
TEST(RangeAltitudeKf, ConstantClimbAccelerationIntegratesExactly) {
  for (const Quat& q : {Quat::Identity(), roll(0.4)}) {
    RangeAltitudeKf kf({}, 0.0);
    const Vec<3> f_n(0.0, 0.0, -(kG + 1.0));  // a_up = −f_z − g = 1 m/s²
    const Vec<3> f_b = q.conjugate() * f_n;
    for (int k = 0; k < 250; ++k) ASSERT_EQ(kf.predict(f_b * 0.004, 0.004, q), Status::Accepted);
    EXPECT_NEAR(kf.height_m(), 0.5, 1e-12);
    EXPECT_NEAR(kf.climb_rate_mps(), 1.0, 1e-12);
    EXPECT_EQ(kf.accel_bias_mps2(), 0.0);
  }
  // A known bias b is subtracted: hovering (u = 0) with b = 0.2 sinks as −½ b t².
  RangeAltitudeKf kf({}, 10.0);
  RangeAltitudeKf::Belief b = kf.belief();
  b.mean(kClimbAccelBias) = 0.2;
  ASSERT_EQ(kf.set_belief(b), Status::Accepted);
  for (int k = 0; k < 100; ++k)
    ASSERT_EQ(kf.predict(Vec<3>(0, 0, -kG * 0.01), 0.01, Quat::Identity()), Status::Accepted);
  EXPECT_NEAR(kf.height_m(), 10.0 - 0.1, 1e-12);
}

// GIVEN an uninformed prior (σ_h = 100 m) WHEN a 2 m range arrives at 0.3 rad roll THEN the
// height is r cos θ and its σ the range σ times cos θ (attitude σ 0): equation (4). Readings
// outside the sensor's range or beyond its tilt are refused with the reason, state untouched.
TEST(RangeAltitudeKf, TiltedRangeBecomesHeightAndLimitsAreRefused) {
  RangeAltitudeParams p;
  p.attitude_sigma_rad = 0.0;
  p.initial_height_sigma_m = 100.0;
  RangeAltitudeKf kf(p, 0.0);
  const HeightFusion f = kf.fuse_range(2.0, roll(0.3));
  ASSERT_EQ(f.status, Status::Accepted);
  EXPECT_EQ(f.reason, HeightRejection::None);
  EXPECT_NEAR(f.height_m, 2.0 * std::cos(0.3), 1e-15);
  EXPECT_NEAR(f.sigma_m, 0.03 * std::cos(0.3), 1e-15);
  // Posterior of a scalar update: h⁺ = z·P/(P + R) (prior mean 0), P⁺ = PR/(P + R). The
  // library's expanded Joseph form P − KCᵀ − CKᵀ + KSKᵀ cancels terms of size P = 1e4 down to
  // ≈ R = 8e-4, so its rounding error is ~P·ε ≈ 1e-12: tolerance 1e-11.
  const double P = 1e4, R = std::pow(0.03 * std::cos(0.3), 2);
  EXPECT_NEAR(kf.height_m(), 2.0 * std::cos(0.3) * P / (P + R), 1e-12);
  EXPECT_NEAR(kf.belief().cov(0, 0), P * R / (P + R), 1e-11);

  const RangeAltitudeKf::Belief before = kf.belief();
  for (double r : {0.0, 0.1, 7.5, 300.0}) {  // a sonar's "no echo" 0, below min, beyond max
    const HeightFusion o = kf.fuse_range(r, Quat::Identity());
    EXPECT_EQ(o.status, Status::OutsideValidity);
    EXPECT_EQ(o.reason, HeightRejection::OutOfRange) << r;
  }
  EXPECT_EQ(kf.fuse_range(2.0, roll(0.6)).reason, HeightRejection::TooTilted);
  EXPECT_EQ(kf.belief().mean, before.mean);
  EXPECT_EQ(kf.belief().cov, before.cov);
}

// The steady state against the discrete algebraic Riccati equation (DARE) of the
// predicted covariance, P = F P Fᵀ − F P Hᵀ (H P Hᵀ + r)⁻¹ H P Fᵀ + Q, solved here by a
// different method: the stable invariant subspace of its symplectic matrix (Laub 1979; the
// filter form is the dual of the control DARE with A = Fᵀ, B = Hᵀ):
//   Z = [Fᵀ + Hᵀr⁻¹H F⁻¹Q, −Hᵀr⁻¹H F⁻¹; −F⁻¹Q, F⁻¹],  [U₁; U₂] its eigenvectors of |λ| < 1,
//   P⁻ = U₂ U₁⁻¹, and the filtered P⁺ = P⁻ − P⁻Hᵀ(HP⁻Hᵀ + r)⁻¹HP⁻.
// The filter runs a range every 50 ms (one 50 ms prediction each), level, from a large
// prior. Convergence is geometric; after 20 000 steps (1000 s) the recursion sits on the
// fixed point to rounding, so the tolerance is 1e-8 relative per entry (the eigenvector
// solution itself is accurate to ~1e-12 for this well-conditioned 3×3 problem).
TEST(RangeAltitudeKf, SteadyStateMatchesTheDiscreteRiccatiSolution) {
  RangeAltitudeParams p;
  p.attitude_sigma_rad = 0.0;
  constexpr double dt = 0.05;
  const VerticalChannel model{.accel_noise_density = p.accel_noise_density,
                              .accel_bias_random_walk = p.accel_bias_random_walk};
  const Mat<3, 3> F = model.F(dt), Q = model.Q(dt), Fi = F.inverse();
  const Mat<1, 3> H(1.0, 0.0, 0.0);
  const double r = p.range_noise_sigma_m * p.range_noise_sigma_m;
  Mat<6, 6> Z;
  const Mat<3, 3> G = H.transpose() * H / r;
  Z << F.transpose() + G * Fi * Q, -G * Fi, -Fi * Q, Fi;
  Eigen::EigenSolver<Mat<6, 6>> es(Z);
  Eigen::Matrix<std::complex<double>, 6, 3> U;
  int n = 0;
  for (int i = 0; i < 6; ++i)
    if (std::abs(es.eigenvalues()(i)) < 1.0) U.col(n++) = es.eigenvectors().col(i);
  ASSERT_EQ(n, 3);
  const Mat<3, 3> P_pred = (U.bottomRows<3>() * U.topRows<3>().inverse()).real();
  const double s = (H * P_pred * H.transpose())(0, 0) + r;
  const Mat<3, 3> P_filt = P_pred - P_pred * H.transpose() * H * P_pred / s;

  p.initial_height_sigma_m = p.initial_climb_rate_sigma_mps = p.initial_accel_bias_sigma_mps2 = 10.0;
  RangeAltitudeKf kf(p, 1.0);
  Mat<3, 3> last_pred;
  for (int k = 0; k < 20000; ++k) {  // hovering level (u = 0); readings of the predicted height
    ASSERT_EQ(kf.predict(Vec<3>(0.0, 0.0, -kG * dt), dt, Quat::Identity()), Status::Accepted);
    last_pred = kf.belief().cov;
    ASSERT_EQ(kf.fuse_range(kf.height_m(), Quat::Identity()).status, Status::Accepted);
  }
  std::printf("DARE: steady σ_h %.5f m, σ_v %.5f m/s, σ_b %.5f m/s² (filtered)\n", std::sqrt(P_filt(0, 0)),
              std::sqrt(P_filt(1, 1)), std::sqrt(P_filt(2, 2)));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(last_pred(i, j), P_pred(i, j), 1e-8 * std::sqrt(P_pred(i, i) * P_pred(j, j))) << i << j;
      EXPECT_NEAR(kf.belief().cov(i, j), P_filt(i, j), 1e-8 * std::sqrt(P_filt(i, i) * P_filt(j, j)))
          << i << j;
    }
}

// ---------------------------------------------------------------------------------------------
// Bad input and allocation

// GIVEN a filter mid-flight WHEN it is fed NaN/Inf, dt ≤ 0 or a zero quaternion THEN it
// returns InvalidInput and its belief is bit-for-bit the same.
TEST(RangeAltitudeKf, BadInputLeavesTheStateUntouched) {
  RangeAltitudeKf kf({}, 2.0);
  ASSERT_EQ(kf.predict(Vec<3>(0.01, 0.0, -kG * 0.004), 0.004, roll(0.1)), Status::Accepted);
  ASSERT_EQ(kf.fuse_range(2.01, roll(0.1)).status, Status::Accepted);
  const RangeAltitudeKf::Belief before = kf.belief();
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const Vec<3> dv(0.0, 0.0, -kG * 0.004);
  EXPECT_EQ(kf.predict(Vec<3>(nan, 0.0, 0.0), 0.004, Quat::Identity()), Status::InvalidInput);
  EXPECT_EQ(kf.predict(Vec<3>(0.0, inf, 0.0), 0.004, Quat::Identity()), Status::InvalidInput);
  EXPECT_EQ(kf.predict(dv, 0.0, Quat::Identity()), Status::InvalidInput);
  EXPECT_EQ(kf.predict(dv, -0.004, Quat::Identity()), Status::InvalidInput);
  EXPECT_EQ(kf.predict(dv, nan, Quat::Identity()), Status::InvalidInput);
  EXPECT_EQ(kf.predict(dv, 0.004, Quat(nan, 0.0, 0.0, 0.0)), Status::InvalidInput);
  EXPECT_EQ(kf.predict(dv, 0.004, Quat(0.0, 0.0, 0.0, 0.0)), Status::InvalidInput);
  EXPECT_EQ(kf.fuse_range(nan, Quat::Identity()).status, Status::InvalidInput);
  EXPECT_EQ(kf.fuse_range(inf, Quat::Identity()).reason, HeightRejection::InvalidInput);
  EXPECT_EQ(kf.fuse_range(2.0, Quat(nan, 0.0, 0.0, 0.0)).status, Status::InvalidInput);
  EXPECT_EQ(kf.fuse_baro(nan).status, Status::InvalidInput);
  EXPECT_EQ(kf.reset(nan), Status::InvalidInput);
  RangeAltitudeKf::Belief bad = before;
  bad.cov(0, 1) = nan;
  EXPECT_EQ(kf.set_belief(bad), Status::InvalidInput);
  bad = before;
  bad.cov(0, 0) = -1.0;
  EXPECT_EQ(kf.set_belief(bad), Status::InvalidInput);
  EXPECT_EQ(kf.belief().mean, before.mean);  // exact: nothing was written
  EXPECT_EQ(kf.belief().cov, before.cov);
}

TEST(RangeAltitudeKf, PredictAndFuseDoNotAllocate) {
  RangeAltitudeKf kf({}, 2.0);
  const Quat q = roll(0.1);
  (void)kf.fuse_range(2.0, q);  // the gate's χ² threshold is computed (and cached) once
  (void)kf.fuse_baro(2.0);
  const long before = test::allocations();
  for (int k = 0; k < 1000; ++k) {
    (void)kf.predict(Vec<3>(0.0, 0.0, -kG * 0.004), 0.004, q);
    if (k % 12 == 0) (void)kf.fuse_range(2.0 / std::cos(0.1), q);
    if (k % 5 == 0) (void)kf.fuse_baro(2.0);
  }
  EXPECT_EQ(test::allocations() - before, 0);
}

// ---------------------------------------------------------------------------------------------
// Simulated flights

// The attitude at time t: slerp between the 100 Hz truth samples (the filter is given the
// true attitude; the test is about the vertical channel, not about attitude estimation).
class TruthCursor {
 public:
  explicit TruthCursor(const std::vector<TruthSample>& truth) : truth_(truth) {}
  Quat attitude(double t) {
    while (j_ + 2 < truth_.size() && truth_[j_ + 1].t_s <= t) ++j_;
    const TruthSample &a = truth_[j_], &b = truth_[j_ + 1];
    const double s = std::clamp((t - a.t_s) / (b.t_s - a.t_s), 0.0, 1.0);
    return a.q_nb.slerp(s, b.q_nb);
  }
  double height(double t) {
    attitude(t);
    const TruthSample &a = truth_[j_], &b = truth_[j_ + 1];
    const double s = std::clamp((t - a.t_s) / (b.t_s - a.t_s), 0.0, 1.0);
    return -((1.0 - s) * a.p_n.z() + s * b.p_n.z());
  }

 private:
  const std::vector<TruthSample>& truth_;
  std::size_t j_ = 0;
};

double climb_accel(const ImuSample& s, const Quat& q) {
  return -((q * Vec<3>(s.delta_velocity_mps / s.dt_s)).z() + kG);
}

struct Flight {
  std::vector<Vec<3>> error;  ///< estimate − truth where IMU and truth samples coincide (50 Hz, after 5 s)
  std::vector<double> error_t;
  std::vector<double> sigma_h;    ///< the filter's σ_h at the same times
  std::vector<double> nees;       ///< of the 3 states (when the bias truth is given)
  std::vector<double> kf_error;   ///< height error after each accepted or gated range reading
  std::vector<double> raw_error;  ///< r cos θ − h of the same readings
  std::vector<HeightFusion> fusions;
  std::vector<double> fusion_range_error;  ///< r − true slant range, per fusion
  std::vector<double> fusion_t;
  double max_abs_error = 0.0;
};

// Flies the filter over a simulated log. Each range reading is fused at the IMU sample that
// follows its time of validity (≤ 4 ms later: ≤ 4 mm at 1 m/s climb, ~1/10 of the range σ),
// converted with the attitude at its own time. `bias_truth` (one per IMU sample), when
// given, is the deterministic error of u, for the NEES.
Flight fly(const FlightLog& log, RangeAltitudeParams p, const std::vector<double>* bias_truth = nullptr,
           bool use_baro = false) {
  Flight out;
  TruthCursor truth(log.truth);
  RangeAltitudeKf kf(p, -log.truth[0].p_n.z());
  std::size_t r = 0, b = 0, t = 0;
  for (std::size_t k = 0; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    EXPECT_EQ(kf.predict(s, truth.attitude(s.t_s - 0.5 * s.dt_s)), Status::Accepted);
    for (; r < log.range.size() && log.range[r].t_s <= s.t_s + 1e-9; ++r) {
      const RangeSample& rs = log.range[r];
      const Quat q = truth.attitude(rs.t_s);
      const HeightFusion f = kf.fuse_range(rs, q);
      const double h = truth.height(rs.t_s);
      const double cos_tilt = (q * Vec<3>::UnitZ()).z();
      out.fusions.push_back(f);
      out.fusion_range_error.push_back(rs.range_m - h / cos_tilt);
      out.fusion_t.push_back(rs.t_s);
      if (f.reason == HeightRejection::None || f.reason == HeightRejection::Gate) {
        out.kf_error.push_back(kf.height_m() - truth.height(s.t_s));
        out.raw_error.push_back(rs.range_m * cos_tilt - h);
      }
    }
    for (; use_baro && b < log.baro.size() && log.baro[b].t_s <= s.t_s + 1e-9; ++b)
      kf.fuse_baro(log.baro[b].altitude_m);
    while (t + 1 < log.truth.size() && log.truth[t].t_s < s.t_s - 1e-9) ++t;
    if (std::abs(log.truth[t].t_s - s.t_s) > 1e-9 || s.t_s < 5.0) continue;
    const TruthSample& x = log.truth[t];
    const Vec<3> e = kf.belief().mean - Vec<3>(-x.p_n.z(), -x.v_n.z(), bias_truth ? (*bias_truth)[k] : 0.0);
    out.error.push_back(e);
    out.error_t.push_back(s.t_s);
    out.sigma_h.push_back(std::sqrt(kf.belief().cov(0, 0)));
    out.max_abs_error = std::max(out.max_abs_error, std::abs(e(0)));
    if (bias_truth) out.nees.push_back(e.dot(kf.belief().cov.ldlt().solve(e)));
  }
  return out;
}

sim::SimulationConfig figure_eight(std::uint64_t seed, double duration_s) {
  sim::SimulationConfig c;
  c.trajectory = sim::FigureEight{Vec<3>{0.0, 0.0, -2.0}, 4.0, 15.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = duration_s;
  c.seed = seed;
  c.wind.mean_n_mps = Vec<3>{3.0, 0.0, 0.0};
  c.flow.enabled = false;
  return c;
}

sim::SimulationConfig height_step(std::uint64_t seed, double duration_s) {
  sim::SimulationConfig c;
  c.trajectory = sim::Step{Vec<3>{0.0, 0.0, -1.0}, Vec<3>{0.0, 0.0, -3.0}, 5.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -1.0};
  c.duration_s = duration_s;
  c.seed = seed;
  c.flow.enabled = false;
  return c;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

RangeAltitudeParams true_attitude_params() {
  RangeAltitudeParams p;
  p.attitude_sigma_rad = 0.0;  // the filter is given the true attitude
  return p;
}

// 60 s of hover at 1 m + a 2 m climb, and of a figure-eight in a 3 m/s wind (tilt up to 11°
// after the start), the simulator's full MEMS IMU (40 mg turn-on bias, scale, misalignment)
// and MB1240-class sonar (σ 3 cm, 20 Hz, 2% dropouts), default parameters: the height error
// right after each range reading has an RMSE below 2 cm (2/3 of the sonar's σ; measured
// 1.1 and 1.2 cm) and at most 0.7 of the raw reading's r cos θ − h (3.0 cm) — the
// accelerometer smooths the range noise; the error stays below 10 cm at every 50 Hz check
// after 5 s (measured at most 4.4 cm, in the climb's transients).
TEST(RangeAltitudeKf, BeatsTheRawRangeInSimulatedFlights) {
  for (const auto& [name, config] :
       {std::pair{"step", height_step(1, 60.0)}, std::pair{"figure-eight", figure_eight(1, 60.0)}}) {
    const FlightLog log = sim::simulate(config);
    const Flight f = fly(log, true_attitude_params());
    std::vector<double> h;
    for (const Vec<3>& e : f.error) h.push_back(e(0));
    const double kf_rmse = rms(f.kf_error), raw_rmse = rms(f.raw_error);
    std::printf(
        "%s: height RMSE %.4f m after range readings (raw r·cos θ %.4f m), %.4f m over all truth "
        "samples, max |error| %.4f m\n",
        name, kf_rmse, raw_rmse, rms(h), f.max_abs_error);
    EXPECT_LT(kf_rmse, 0.02) << name;
    EXPECT_LT(kf_rmse, 0.7 * raw_rmse) << name;
    EXPECT_LT(f.max_abs_error, 0.10) << name;
  }
}

// Monte Carlo consistency over 40 simulated flights (seeds 200..239), 20 s each: hover at 1 m
// and a 2 m climb at 5 s, NEES of all three states after 5 s (751 steps a flight). A
// consistency test gives the filter the truth's model: the simulator's MEMS accelerometer
// with the errors the 3-state model has (turn-on bias, bias walk, white noise, quantisation),
// scale factor and misalignment off, and the filter its true N = 120 µg/√Hz and K = 4e-4
// m/s³/√Hz. The bias truth is the deterministic error of u: the same flight is simulated
// twice more with the same seed (every random stream is seeded, and the flight controller
// flies on the true state, so the flight is identical), once with the white noise and
// quantisation off and once ideal; the difference of their u (1), per IMU sample, is b.
// ANEES over 40 runs must lie in the two-sided 99% interval of χ²(3·40)/40 = [2.10, 4.09] at
// ≥ 90% of the steps and its mean within ±15% of 3. (The ranges are fused up to 4 ms late,
// about 4 mm during the climb against σ_h ≈ 9 mm: the ANEES rises above the interval there.)
// Out of the model: in a figure-eight the horizontal turn-on biases (40 mg) leak into u as
// b_xy sin θ, and with this tight K the ANEES is in the thousands; the default K = 2e-2
// absorbs it for accuracy (BeatsTheRawRangeInSimulatedFlights), not for consistency.
TEST(RangeAltitudeKf, NeesInsideChiSquareBoundsOverFortyFlights) {
  constexpr int kRuns = 40;
  std::vector<double> sum;
  for (int run = 0; run < kRuns; ++run) {
    sim::SimulationConfig c = height_step(200 + run, 20.0);
    c.imu.accel.scale_factor.setZero();
    c.imu.accel.misalignment_rad.setZero();
    const FlightLog log = sim::simulate(c);
    sim::SimulationConfig c_det = c;
    c_det.imu.accel.noise_density = 0.0;
    c_det.imu.accel.resolution = 0.0;
    const FlightLog det = sim::simulate(c_det);
    sim::SimulationConfig c_ideal = c;
    c_ideal.imu.accel = sim::InertialSensorParams{};
    const FlightLog ideal = sim::simulate(c_ideal);
    ASSERT_EQ(det.imu.size(), log.imu.size());
    ASSERT_EQ(ideal.imu.size(), log.imu.size());
    TruthCursor truth(log.truth);
    std::vector<double> bias(log.imu.size());
    for (std::size_t k = 0; k < log.imu.size(); ++k) {
      const Quat q = truth.attitude(log.imu[k].t_s - 0.5 * log.imu[k].dt_s);
      bias[k] = climb_accel(det.imu[k], q) - climb_accel(ideal.imu[k], q);
    }
    RangeAltitudeParams p = true_attitude_params();
    p.accel_noise_density = c.imu.accel.noise_density;
    p.accel_bias_random_walk = c.imu.accel.bias_random_walk;
    const Flight f = fly(log, p, &bias);
    if (sum.empty()) sum.assign(f.nees.size(), 0.0);
    ASSERT_EQ(f.nees.size(), sum.size());
    for (std::size_t k = 0; k < sum.size(); ++k) sum[k] += f.nees[k];
  }
  const ChiSquareInterval bounds = average_chi_square_interval(0.99, 3, kRuns);
  int inside = 0;
  double mean = 0.0;
  for (double s : sum) {
    inside += s / kRuns >= bounds.lower && s / kRuns <= bounds.upper;
    mean += s / kRuns;
  }
  mean /= static_cast<double>(sum.size());
  std::printf("altitude NEES (3 dof) over %d flights: mean %.3f, %d of %zu steps inside [%.3f, %.3f]\n",
              kRuns, mean, inside, sum.size(), bounds.lower, bounds.upper);
  EXPECT_GE(inside, 0.9 * static_cast<double>(sum.size()));
  EXPECT_NEAR(mean / 3.0, 1.0, 0.15);
}

// GIVEN a hover + step flight whose sonar has ±1 m spikes on 5% of its readings from 5 s, a
// 1 s window of +300 m readings (a lidar's "nothing seen") at 20 s and a 3 s outage at 30 s,
// WHEN the filter flies it THEN every spike is rejected by the χ² gate (a 1 m spike is ~30σ of
// S), every +300 m reading as out of range, at most 0.5% of the clean readings are gated
// (the 0.9999 gate's false-alarm rate is 0.01%; the rest is the unmodelled), the height RMSE
// outside the outage stays within 10% of the same flight without faults (every stream but the
// fault's own is identical: sim/faults.hpp), the error at the end of the outage is inside the
// filter's own 3σ_h and below 25 cm (coasting 3 s on the accelerometer: ½ δb t² with the
// default K = 2e-2, whose steady bias σ ≈ 2.4 cm/s² (the DARE test) lets σ_h grow to
// ≈ 18 cm), and the first reading after it is fused.
TEST(RangeAltitudeKf, RejectsSpikesAndOutOfRangeReadingsAndBridgesADropout) {
  const sim::SimulationConfig clean = height_step(7, 60.0);
  sim::SimulationConfig faulty = clean;
  faulty.sensor_faults = {
      {.channel = sim::SensorChannel::Range,
       .kind = sim::SensorFaultKind::Spike,
       .start_s = 5.0,
       .magnitude = Vec<3>(1.0, 0.0, 0.0),
       .probability = 0.05},
      {.channel = sim::SensorChannel::Range,
       .kind = sim::SensorFaultKind::BiasStep,
       .start_s = 20.0,
       .end_s = 21.0,
       .magnitude = Vec<3>(300.0, 0.0, 0.0)},
      {.channel = sim::SensorChannel::Range,
       .kind = sim::SensorFaultKind::Dropout,
       .start_s = 30.0,
       .end_s = 33.0},
  };
  const Flight f_clean = fly(sim::simulate(clean), true_attitude_params());
  const Flight f = fly(sim::simulate(faulty), true_attitude_params());
  int spikes = 0, spikes_rejected = 0, far = 0, far_refused = 0, good = 0, good_gated = 0;
  bool first_after_outage_checked = false;
  for (std::size_t i = 0; i < f.fusions.size(); ++i) {
    const HeightFusion& x = f.fusions[i];
    const double e = f.fusion_range_error[i];
    EXPECT_FALSE(f.fusion_t[i] >= 30.0 && f.fusion_t[i] < 33.0 - 1e-9) << "a reading inside the outage";
    if (e > 100.0) {
      ++far;
      far_refused += x.reason == HeightRejection::OutOfRange;
    } else if (std::abs(e) > 0.5) {
      ++spikes;
      spikes_rejected += x.reason == HeightRejection::Gate;
    } else {
      ++good;
      good_gated += x.reason == HeightRejection::Gate;
      if (!first_after_outage_checked && f.fusion_t[i] >= 33.0 - 1e-9) {
        EXPECT_EQ(x.status, Status::Accepted) << "first reading after the outage";
        first_after_outage_checked = true;
      }
    }
  }
  // The height error and σ_h at the end of the outage (both grow to its end).
  double outage_error = 0.0, outage_sigma = 0.0;
  std::vector<double> h_clean, h;  // outside the outage, where the flights are comparable
  ASSERT_EQ(f.error.size(), f_clean.error.size());
  for (std::size_t i = 0; i < f.error.size(); ++i) {
    if (f.error_t[i] >= 30.0 && f.error_t[i] < 33.0) {
      outage_error = std::abs(f.error[i](0));
      outage_sigma = f.sigma_h[i];
    } else {
      h.push_back(f.error[i](0));
      h_clean.push_back(f_clean.error[i](0));
    }
  }
  std::printf(
      "faults: %d/%d spikes gated, %d/%d +300 m readings out of range, %d/%d clean readings gated; "
      "height RMSE %.4f m (clean flight %.4f m) outside the outage; error at the end of the 3 s outage %.4f "
      "m "
      "(filter σ_h %.4f m)\n",
      spikes_rejected, spikes, far_refused, far, good_gated, good, rms(h), rms(h_clean), outage_error,
      outage_sigma);
  EXPECT_GT(spikes, 50);
  EXPECT_EQ(spikes_rejected, spikes);
  EXPECT_EQ(far, 20);
  EXPECT_EQ(far_refused, far);
  EXPECT_LE(good_gated, 0.005 * good);
  EXPECT_LT(rms(h), 1.1 * rms(h_clean));
  EXPECT_LT(outage_error, 3.0 * outage_sigma);
  EXPECT_LT(outage_error, 0.25);
  EXPECT_TRUE(first_after_outage_checked);
}

// GIVEN a climb from 2 m to 12 m, above the sonar's 7 m, WHEN the barometer (σ 0.3 m, bias
// walk 0.01 m/√s in the simulator) is fused too THEN the height error above the sonar's reach
// stays below 0.5 m RMS (the baro's σ/√(rate × filter time constant) plus its drift), while
// without the barometer it grows on the accelerometer alone; back below 7 m the sonar takes
// over again.
TEST(RangeAltitudeKf, BarometerCarriesTheHeightBeyondTheSonarsReach) {
  sim::SimulationConfig c;
  c.trajectory =
      sim::Waypoints{{Vec<3>{0, 0, -2}, Vec<3>{0, 0, -12}, Vec<3>{0, 0, -12}, Vec<3>{0, 0, -2}}, 1.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = 40.0;
  c.flow.enabled = false;
  const FlightLog log = sim::simulate(c);
  const Flight with = fly(log, true_attitude_params(), nullptr, true);
  const Flight without = fly(log, true_attitude_params(), nullptr, false);
  TruthCursor truth(log.truth);
  std::vector<double> high_with, high_without;
  ASSERT_EQ(with.error.size(), without.error.size());
  for (std::size_t i = 0; i < with.error.size(); ++i) {
    const double h = truth.height(with.error_t[i]);
    if (h > 8.0) {
      high_with.push_back(with.error[i](0));
      high_without.push_back(without.error[i](0));
    }
  }
  std::printf("baro: height RMSE above 8 m %.3f m with the barometer, %.3f m without (%zu samples)\n",
              rms(high_with), rms(high_without), high_with.size());
  ASSERT_GT(high_with.size(), 300u);  // ≈ 9 s above 8 m, at 50 Hz
  EXPECT_LT(rms(high_with), 0.5);
  EXPECT_LT(rms(high_with), rms(high_without));
  EXPECT_LT(std::abs(with.error.back()(0)), 0.05);  // the sonar again at the end, at 2 m
}

// ---------------------------------------------------------------------------------------------
// The real flight: PX4's EKF replay "optical flow" sample (data README). No truth, so the
// check is the innovations' statistics: NIS of the readings that reach the gate.

std::filesystem::path px4_replay_dir() { return UAVKF_PX4_REPLAY_DIR; }

TEST(RangeAltitudeKf, InnovationStatisticsOnAPx4Flight) {
  const std::filesystem::path dir = px4_replay_dir();
  if (!std::filesystem::is_directory(dir))
    GTEST_SKIP() << dir << " not found (PX4 ecl's EKF replay sample data, see ../shared/data/README.md)";
  const FlightLog log = io::read_px4_replay_csv(dir).log;
  ASSERT_FALSE(log.imu.empty());
  ASSERT_FALSE(log.range.empty());
  RangeAltitudeParams p;
  // Tuned on this flight (a scan over N ∈ {0.01..0.1}, σ_r ∈ {0.01..0.03}): σ_r decides the
  // NIS (0.01 m: mean NIS 14, 0.03 m: 1.0, for any N); N = 0.02 m/s²/√Hz for the airframe's
  // vibration, four times the simulator default.
  p.accel_noise_density = 0.02;
  p.range_noise_sigma_m = 0.03;
  p.attitude_sigma_rad = 0.02;  // Mahony's tilt
  p.min_range_m = 0.1;          // 0 m: "no echo" while on the ground, as logged
  Mahony ahrs(MahonyParams{.kp = 0.5, .ki = 0.01});
  RangeAltitudeKf kf(p);
  bool started = false;
  std::size_t r = 0;
  int zeros = 0, beyond = 0, gated = 0, reached = 0, nis_below_3_84 = 0;
  double nis_sum = 0.0;
  for (const ImuSample& s : log.imu) {
    ahrs.update(s.gyro_radps, s.accel_mps2, s.dt_s);
    if (started) {
      EXPECT_EQ(kf.predict(s, ahrs.q_nb()), Status::Accepted);
    }
    for (; r < log.range.size() && log.range[r].t_s <= s.t_s + 1e-9; ++r) {
      const RangeSample& rs = log.range[r];
      if (!started) {  // start at the first in-range reading (take-off)
        if (rs.range_m < p.min_range_m || rs.range_m > p.max_range_m) continue;
        kf.reset(rs.range_m);
        started = true;
        continue;
      }
      const HeightFusion f = kf.fuse_range(rs, ahrs.q_nb());
      zeros += rs.range_m == 0.0 && f.reason == HeightRejection::OutOfRange;
      beyond += rs.range_m > 250.0 && f.reason == HeightRejection::OutOfRange;
      if (rs.t_s < 60.0 || rs.t_s > 320.0) continue;  // in flight, settled
      if (f.reason != HeightRejection::None && f.reason != HeightRejection::Gate) continue;
      ++reached;
      gated += f.reason == HeightRejection::Gate;
      nis_sum += f.report.nis;
      nis_below_3_84 += f.report.nis <= 3.841;
    }
  }
  const double mean_nis = nis_sum / reached;
  const double share_95 = static_cast<double>(nis_below_3_84) / reached;
  std::printf(
      "PX4 flight: %d readings reached the gate in flight, %d gated (%.2f%%); mean NIS %.3f, "
      "%.1f%% below χ²₁(0.95) = 3.84; refused: %d zero readings, %d beyond 250 m; final h %.2f m\n",
      reached, gated, 100.0 * gated / reached, mean_nis, 100.0 * share_95, zeros, beyond, kf.height_m());
  ASSERT_TRUE(started);
  EXPECT_GT(reached, 4000);
  EXPECT_LT(gated, 0.02 * reached);
  EXPECT_GT(zeros, 500);  // the logged "no echo" readings were refused as out of range,
  EXPECT_GT(beyond, 40);  // not fed to the gate
  // A consistent filter has mean NIS 1 and 95% of NIS below 3.84. The readings are real
  // (correlated innovations, a sensor quantised to 1 cm, an AHRS attitude), so the bands check
  // that the statistics hold on real data, not the 0.02 standard error of 4900 independent
  // draws: mean NIS within [0.7, 1.4] (measured 1.04), 90–99% below 3.84 (95.7%), < 2% gated
  // (0.55%).
  EXPECT_GT(mean_nis, 0.7);
  EXPECT_LT(mean_nis, 1.4);
  EXPECT_GT(share_95, 0.90);
  EXPECT_LT(share_95, 0.99);
}

}  // namespace test_altitude_kf
}  // namespace uavkf::nav
