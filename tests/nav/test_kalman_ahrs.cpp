// The Kalman AHRS (MEKF and quaternion UKF) on synthetic IMU data with known truth: NEES
// inside its chi-square bounds over Monte Carlo runs when the noise is as modelled, gyro-bias
// convergence, magnetic-disturbance rejection, rest detection, dropped samples, bad input.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/nees.hpp"
#include "uavkf/nav/heading_update.hpp"
#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {
namespace test_kalman_ahrs {

constexpr double kDeg = std::numbers::pi / 180.0;
const Vec3 kField{0.2, 0.0, 0.45};  // NED, gauss (dip ≈ 66°)
constexpr double kG = 9.81;

struct Sample {
  Vec3 gyro, accel, mag;
  Quat truth;
  Vec3 bias;
};

// Truth q_{k+1} = q_k ⊗ Exp(ω_k dt) with a smooth multi-axis rate (or still); gyro = ω + b +
// white noise of density N (σ = N/√dt per sample); accel = R ᵀ(0, 0, −g) + n_a; mag = Rᵀ m_n + n_m.
struct Synthetic {
  double dt = 0.01, gyro_density = 0.004, accel_sigma = 0.05, mag_sigma = 0.002;
  double rate_amplitude = 0.8;  // rad/s
  Vec3 bias{0.01, -0.02, 0.015};

  std::vector<Sample> run(double duration_s, std::uint64_t seed) const {
    std::mt19937_64 g(seed);
    std::normal_distribution<double> n;
    Quat q(Eigen::AngleAxisd(0.3, Vec3::UnitZ()));
    std::vector<Sample> out;
    const int steps = static_cast<int>(duration_s / dt);
    for (int k = 0; k < steps; ++k) {
      const double t = k * dt;
      const Vec3 omega =
          rate_amplitude * Vec3(std::sin(0.7 * t), std::cos(0.5 * t), 0.6 * std::sin(0.3 * t + 1.0));
      q = (q * so3::exp<double>(Vec3(omega * dt))).normalized();
      Sample s;
      s.truth = q;
      s.bias = bias;
      s.gyro = omega + bias + gyro_density / std::sqrt(dt) * Vec3(n(g), n(g), n(g));
      s.accel = q.conjugate() * Vec3(0, 0, -kG) + accel_sigma * Vec3(n(g), n(g), n(g));
      s.mag = q.conjugate() * kField + mag_sigma * Vec3(n(g), n(g), n(g));
      out.push_back(s);
    }
    return out;
  }
};

// The filter told the truth's noise: accelerometer σ as generated (no dynamics to absorb),
// heading σ from the magnetometer noise over the horizontal field.
KalmanAhrsParams matched(const Synthetic& s) {
  KalmanAhrsParams p;
  p.gyro_noise_density = s.gyro_density;
  p.gyro_bias_random_walk = 1e-7;
  p.initial_bias_sigma_radps = 0.03;
  p.accel_sigma_mps2 = s.accel_sigma;
  p.accel_gate_probability = 1.0 - 1e-12;
  p.heading_sigma_rad = s.mag_sigma / kField.head<2>().norm();
  return p;
}

Vec<6> error_of(const auto& ahrs, const Sample& s) {
  Vec<6> e;
  e << so3::log<double>(Quat(s.truth.conjugate() * ahrs.attitude())), ahrs.gyro_bias() - s.bias;
  return e;  // estimate ⊟ truth, body frame
}

// 40 runs × 30 s: the Monte Carlo mean of NEES (6 dof) at each step inside the two-sided 99%
// interval of χ²(6·40)/40 for at least 90% of the steps after the first second (the MEKF is
// linearised, so a few steps may fall outside; 99% bounds keep a correct filter from failing
// by chance over 3000 correlated steps).
template <class Ahrs>
void expect_consistent(const char* name) {
  const Synthetic sim;
  const int runs = 40;
  eval::MonteCarloAverage nees;
  for (int r = 0; r < runs; ++r) {
    const std::vector<Sample> data = sim.run(30.0, 100 + r);
    Ahrs ahrs(matched(sim));
    std::vector<double> run(data.size());
    for (std::size_t k = 0; k < data.size(); ++k) {
      ASSERT_EQ(ahrs.update(data[k].gyro, data[k].accel, &data[k].mag, sim.dt).status, Status::Accepted);
      run[k] = eval::nees(error_of(ahrs, data[k]), ahrs.belief().cov);
    }
    nees.add_run(run);
  }
  const eval::AverageConsistency c = nees.check(0.99, 6, 100);
  std::printf("%s: mean NEES %.2f (dof 6), %d of %d steps inside [%.2f, %.2f]\n", name, c.mean, c.inside,
              c.steps, c.interval.lower, c.interval.upper);
  EXPECT_GE(c.inside, 0.9 * c.steps);
}

TEST(KalmanAhrs, MekfNeesInsideChiSquareBounds) { expect_consistent<AttitudeMekf>("MEKF"); }
TEST(KalmanAhrs, UkfNeesInsideChiSquareBounds) { expect_consistent<AttitudeUkf>("UKF"); }

// 60 s of motion: the bias (0.01–0.02 rad/s) is found to better than 0.001 rad/s per axis
// (its posterior σ at the end is ≈ 2e-4 rad/s; 0.001 is 5σ).
TEST(KalmanAhrs, GyroBiasConverges) {
  const Synthetic sim;
  const std::vector<Sample> data = sim.run(60.0, 7);
  AttitudeMekf ahrs(matched(sim));
  for (const Sample& s : data) ahrs.update(s.gyro, s.accel, &s.mag, sim.dt);
  std::printf("bias error %.2e rad/s\n", (ahrs.gyro_bias() - sim.bias).norm());
  EXPECT_LT((ahrs.gyro_bias() - sim.bias).cwiseAbs().maxCoeff(), 1e-3);
}

double heading_error_deg(const Quat& estimate, const Quat& truth) {
  const Quat e = estimate * truth.conjugate();  // world frame
  return 2.0 * std::atan2(std::abs(e.z()), std::abs(e.w())) / kDeg;
}

// GIVEN a filter tracking heading on the magnetometer
// WHEN a magnet near the sensor adds 0.3 G for 20 s
// THEN the disturbance is flagged, heading is held on the gyro — its error stays below 3σ of
//      the gyro's heading random walk over 20 s, 3 · 0.004 rad/√s · √20 s = 3.1° — whereas a
//      filter that trusts every sample is pulled off by tens of degrees.
TEST(KalmanAhrs, MagneticDisturbanceIsRejected) {
  const Synthetic sim;
  std::vector<Sample> data = sim.run(60.0, 11);
  for (std::size_t k = 2000; k < 4000; ++k) data[k].mag += Vec3(0.3, 0.1, 0.0);  // body frame
  KalmanAhrsParams trusting_params = matched(sim);
  trusting_params.mag_norm_tolerance = 1e9;
  trusting_params.mag_dip_tolerance_rad = 1e9;
  AttitudeMekf guarded(matched(sim)), trusting(trusting_params);
  double worst_guarded = 0.0, worst_trusting = 0.0;
  bool flagged = true;
  for (std::size_t k = 0; k < data.size(); ++k) {
    const AhrsUpdate r = guarded.update(data[k].gyro, data[k].accel, &data[k].mag, sim.dt);
    trusting.update(data[k].gyro, data[k].accel, &data[k].mag, sim.dt);
    if (k >= 2000 && k < 4000) {
      flagged = flagged && guarded.magnetic_disturbance() && r.mag == Status::GatedOut;
      worst_guarded = std::max(worst_guarded, heading_error_deg(guarded.attitude(), data[k].truth));
      worst_trusting = std::max(worst_trusting, heading_error_deg(trusting.attitude(), data[k].truth));
    }
  }
  std::printf("heading error during the disturbance: guarded %.2f deg, trusting %.2f deg\n", worst_guarded,
              worst_trusting);
  EXPECT_TRUE(flagged);
  EXPECT_LT(worst_guarded, 3.0 * sim.gyro_density * std::sqrt(20.0) / kDeg);
  EXPECT_GT(worst_trusting, 10.0);
  EXPECT_FALSE(guarded.magnetic_disturbance());  // the field is back
}

// GIVEN a 6D filter (no magnetometer: the vertical gyro bias is unobservable in motion-free
// data) standing still
// WHEN it has been still for rest_time_s
// THEN rest is detected and the gyro's bias is read off it, z included — to 4σ of the mean
//      of the gyro samples seen at rest (N/√dt per sample over ≥ 18.5 s at 100 Hz:
//      σ = 0.004/√18.5 = 9.3e-4 rad/s) — and
// WHEN it moves again THEN rest ends at once.
TEST(KalmanAhrs, RestDetectionEstimatesTheBias) {
  Synthetic still;
  still.rate_amplitude = 0.0;
  const std::vector<Sample> data = still.run(20.0, 5);
  AttitudeMekf ahrs(matched(still));
  for (std::size_t k = 0; k < data.size(); ++k) {
    ahrs.update(data[k].gyro, data[k].accel, nullptr, still.dt);
    if (k == 100) {
      EXPECT_FALSE(ahrs.at_rest()) << "1 s: not yet";
    }
  }
  EXPECT_TRUE(ahrs.at_rest());
  std::printf("bias error at rest %.2e rad/s\n", (ahrs.gyro_bias() - still.bias).norm());
  EXPECT_LT((ahrs.gyro_bias() - still.bias).cwiseAbs().maxCoeff(),
            4.0 * still.gyro_density / std::sqrt(18.5));
  EXPECT_FALSE(ahrs.update(Vec3(0.5, 0.0, 0.0), data.back().accel, nullptr, still.dt).at_rest);
  EXPECT_FALSE(ahrs.at_rest());
}

// 30% of the samples lost at random and the time steps jittered ±30%: each kept sample
// carries its own dt, and the attitude stays within 1° (the same data complete: ≈ 0.1–0.2°).
TEST(KalmanAhrs, DroppedSamplesAndIrregularSteps) {
  const Synthetic sim;
  const std::vector<Sample> data = sim.run(40.0, 13);
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  AttitudeMekf ahrs(matched(sim));
  double since_last = 0.0, worst = 0.0;
  int kept = 0;
  for (std::size_t k = 0; k < data.size(); ++k) {
    since_last += sim.dt;
    if (k > 0 && u(g) < 0.3) continue;
    // The gyro sample is the mean rate over its interval: for a dropped run, the last one
    // stands for all (what a driver that lost samples delivers).
    ASSERT_EQ(ahrs.update(data[k].gyro, data[k].accel, &data[k].mag, since_last).status, Status::Accepted);
    since_last = 0.0;
    ++kept;
    if (k > 500)
      worst =
          std::max(worst, so3::log<double>(Quat(data[k].truth.conjugate() * ahrs.attitude())).norm() / kDeg);
  }
  std::printf("kept %d of %zu samples, worst attitude error %.3f deg\n", kept, data.size(), worst);
  EXPECT_LT(worst, 1.0);
}

// On the quadrotor simulator: 60 s of hover in a 3 m/s wind with light Dryden turbulence,
// the consumer MEMS IMU (gyro turn-on bias 0.5°/s, scale and misalignment errors), each
// 100 Hz magnetometer sample given with the first IMU sample at or after it, declination
// told, default parameters. The accelerometer's turn-on bias is set to zero here: an AHRS
// cannot tell it from tilt (40 mg is 2.3° of inclination, and tan(dip) times that in
// heading) — the INS estimates it. Once the gyro's turn-on bias is learned (from 20 s on) the
// attitude error RMS stays below 1° (measured 0.59°) and below Madgwick's on the same flight
// (1.22°; it has no bias state). Before that the MEKF is the slower of the two: its default
// accelerometer σ (6 m/s², chosen for hand-held BROAD motion) corrects a 0.5°/s bias
// slowly; from 5 s on the RMS is 1.69° against Madgwick's 1.19°.
template <class Ahrs>
void expect_accurate_in_simulated_flight(const char* name) {
  sim::SimulationConfig c;
  c.trajectory = sim::Hover{Vec3{0.0, 0.0, -2.0}};
  c.initial.p_n = Vec3{0.0, 0.0, -2.0};
  c.duration_s = 60.0;
  c.wind.mean_n_mps = Vec3{3.0, 0.0, 0.0};
  c.wind.turbulence.wind_speed_20ft_mps = 7.7;
  c.imu.accel.turn_on_bias_sigma = 0.0;
  c.flow.enabled = c.range.enabled = false;
  const FlightLog log = sim::simulate(c);
  KalmanAhrsParams p;
  p.declination_rad = c.mag.declination_rad;
  Ahrs ahrs(p);
  Madgwick madgwick({.beta = 0.12});
  madgwick.set_state(
      {*attitude_from_accel_mag(log.imu[0].accel_mps2, &log.mag[0].field_b_gauss, c.mag.declination_rad)});
  std::size_t m = 0, t = 0, counted = 0;
  double sq = 0.0, sq_madgwick = 0.0;
  const Quat true_from_magnetic(Eigen::AngleAxisd(c.mag.declination_rad, Vec3::UnitZ()));
  for (const ImuSample& s : log.imu) {
    const Vec3* mag = nullptr;
    if (m < log.mag.size() && log.mag[m].t_s <= s.t_s + 1e-9) mag = &log.mag[m++].field_b_gauss;
    ASSERT_EQ(ahrs.update(s.gyro_radps, s.accel_mps2, mag, s.dt_s).status, Status::Accepted);
    if (mag) {
      madgwick.update(s.gyro_radps, s.accel_mps2, *mag, s.dt_s);
    } else {
      madgwick.update(s.gyro_radps, s.accel_mps2, s.dt_s);
    }
    while (t + 1 < log.truth.size() && log.truth[t].t_s < s.t_s - 1e-9) ++t;
    if (s.t_s < 20.0 || std::abs(log.truth[t].t_s - s.t_s) > 1e-9) continue;
    sq += so3::log<double>(Quat(log.truth[t].q_nb.conjugate() * ahrs.attitude())).squaredNorm();
    // Madgwick's frame is magnetic north: rotate it by the declination first.
    sq_madgwick +=
        so3::log<double>(Quat(log.truth[t].q_nb.conjugate() * true_from_magnetic * madgwick.q_nb()))
            .squaredNorm();
    ++counted;
  }
  const double rms_deg = std::sqrt(sq / static_cast<double>(counted)) / kDeg;
  const double madgwick_deg = std::sqrt(sq_madgwick / static_cast<double>(counted)) / kDeg;
  std::printf("%s in simulated hover in turbulence, from 20 s: attitude RMS %.3f deg (Madgwick %.3f deg)\n",
              name, rms_deg, madgwick_deg);
  EXPECT_LT(rms_deg, 1.0);
  EXPECT_LT(rms_deg, madgwick_deg);
}

TEST(KalmanAhrs, MekfAccurateInSimulatedFlight) { expect_accurate_in_simulated_flight<AttitudeMekf>("MEKF"); }
TEST(KalmanAhrs, UkfAccurateInSimulatedFlight) { expect_accurate_in_simulated_flight<AttitudeUkf>("UKF"); }

TEST(KalmanAhrs, BadInputLeavesTheStateUntouched) {
  const Synthetic sim;
  const std::vector<Sample> data = sim.run(1.0, 1);
  AttitudeMekf ahrs;
  for (const Sample& s : data) ahrs.update(s.gyro, s.accel, &s.mag, sim.dt);
  const auto before = ahrs.belief();
  const Vec3 nan = Vec3::Constant(std::nan(""));
  EXPECT_EQ(ahrs.update(nan, data[0].accel, &data[0].mag, sim.dt).status, Status::InvalidInput);
  EXPECT_EQ(ahrs.update(data[0].gyro, data[0].accel, &nan, sim.dt).status, Status::InvalidInput);
  EXPECT_EQ(ahrs.update(data[0].gyro, data[0].accel, &data[0].mag, -0.01).status, Status::InvalidInput);
  EXPECT_EQ(ahrs.update(data[0].gyro, data[0].accel, &data[0].mag, 0.0).status, Status::InvalidInput);
  EXPECT_EQ(ahrs.update(data[0].gyro, Vec3::Constant(INFINITY), nullptr, sim.dt).status,
            Status::InvalidInput);
  EXPECT_EQ(ahrs.belief().mean.get<0>().coeffs(), before.mean.get<0>().coeffs());
  EXPECT_EQ(ahrs.belief().mean.get<1>(), before.mean.get<1>());
  EXPECT_EQ(ahrs.belief().cov, before.cov);
  // A zero accelerometer (free fall, a dead sensor) is no gravity reference: the gyro
  // prediction alone, the covariance grows by exactly the process noise's trace.
  const AhrsUpdate r = ahrs.update(data[0].gyro, Vec3::Zero(), nullptr, sim.dt);
  EXPECT_EQ(r.status, Status::Accepted);
  EXPECT_FALSE(r.accel.has_value());
  EXPECT_FALSE(r.mag.has_value());
  EXPECT_GT(ahrs.belief().cov.trace(), before.cov.trace());
  EXPECT_TRUE(ahrs.belief().cov.allFinite());
}

// The analytic Jacobians of the models against central differences of x ⊞ δ (1e-6 rad steps;
// the difference is second order, below 1e-8), and TRIAD against a known attitude.
// The heading update is a measurement model + consider policy through the filters' own
// update(): the Schmidt form (Simon 2006, sec. 7.4) written out — S and the Joseph covariance
// with the full J, the gain K = P Hᵀ / S kept along u = R(q̂)ᵀ e_z in the attitude and
// gyro-bias blocks — for the EKF (to rounding) and the UKF (its sigma points through the
// linear model: to sigma-point round-off), and tilt does not move.
TEST(HeadingUpdate, IsTheSchmidtUpdateThroughEitherFilter) {
  const AttitudeState x(so3::exp<double>(Vec3(0.3, -0.5, 1.2)), Vec3(0.01, -0.02, 0.03));
  Mat<6, 6> A = Mat<6, 6>::Identity();
  A.topRightCorner<3, 3>() << 0.2, -0.1, 0.3, 0.05, 0.1, -0.2, 0.1, 0.3, 0.1;
  const Mat<6, 6> P = 0.01 * A * A.transpose() + 1e-3 * Mat<6, 6>::Identity();
  const HeadingObservation o =
      observe_heading(x.get<0>(), x.get<0>().conjugate() * Vec3(0.1, 0.15, 0.45), 0.0);
  ASSERT_TRUE(std::isfinite(o.innovation));
  const double var = 0.04;

  Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
  H.leftCols<3>() = o.J;
  const double S = (H * P * H.transpose())(0, 0) + var;
  const Vec<6> K_kalman = P * H.transpose() / S;
  const Vec3& u = o.heading_axis_b;
  Vec<6> K;
  K << u * u.dot(K_kalman.head<3>()), u * u.dot(K_kalman.tail<3>());
  const Mat<6, 6> I_KH = Mat<6, 6>::Identity() - K * H;
  const Mat<6, 6> P_expected = I_KH * P * I_KH.transpose() + var * K * K.transpose();
  const AttitudeState x_expected = boxplus(x, Vec<6>(K * o.innovation));

  auto fuse = [&](const auto& filter, Gaussian<AttitudeState>& b) {
    return filter.update(b, HeadingCorrection<AttitudeState>{b.mean, o.J}, Vec<1>(o.innovation),
                         Mat<1, 1>(var), Consider{Standard{}, HeadingGain<AttitudeState>{u}});
  };
  const GyroAttitudeModel f;
  Gaussian<AttitudeState> ekf_belief{x, P}, ukf_belief{x, P}, transitional{x, P};
  const auto ekf_report = fuse(Ekf{f}, ekf_belief);
  const auto ukf_report = fuse(Ukf{f}, ukf_belief);
  ASSERT_EQ(ekf_report.status, Status::Accepted);
  ASSERT_EQ(ukf_report.status, Status::Accepted);
  EXPECT_NEAR(ekf_report.S(0, 0), S, 1e-15);
  EXPECT_LT((ekf_belief.cov - P_expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(boxminus(ekf_belief.mean, x_expected).norm(), 1e-15);
  EXPECT_LT((ukf_belief.cov - P_expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(boxminus(ukf_belief.mean, x_expected).norm(), 1e-12);
  // Tilt does not move: the attitude step is along u only.
  const Vec3 step = boxminus(ekf_belief.mean, x).head<3>();
  EXPECT_LT((step - u * u.dot(step)).norm(), 1e-15);
  ASSERT_TRUE(update_heading(transitional, o, var));  // the INS's path until it fuses the model
  EXPECT_LT((transitional.cov - P_expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(AttitudeModels, AnalyticJacobiansMatchNumericOnes) {
  const AttitudeState x(so3::exp<double>(Vec3(0.3, -0.5, 1.2)), Vec3(0.01, -0.02, 0.03));
  constexpr double h = 1e-6;
  const GyroAttitudeModel f{.omega_measured = Vec3(0.5, -1.0, 2.0)};
  Mat<6, 6> F;
  const AttitudeState fx = f(x, 0.01, &F);
  const GravitySpecificForce g;
  Mat<3, 6> G;
  g(x, &G);
  const Vec3 mag = x.get<0>().conjugate() * Vec3(0.2, 0.05, 0.45);
  const HeadingObservation o = observe_heading(x.get<0>(), mag, 0.0);
  for (int i = 0; i < 6; ++i) {
    const Vec<6> d = Vec<6>::Unit(i) * h;
    const AttitudeState xp = boxplus(x, d), xm = boxplus(x, Vec<6>(-d));
    const Vec<6> dF = (boxminus(f(xp, 0.01), fx) - boxminus(f(xm, 0.01), fx)) / (2 * h);
    EXPECT_LT((dF - F.col(i)).norm(), 1e-8) << "F column " << i;
    const Vec3 dG = (g(xp) - g(xm)) / (2 * h);
    EXPECT_LT((dG - G.col(i)).norm(), 1e-7) << "H column " << i;
    if (i < 3) {
      // The truth is x ⊞ δ (its field reading Rᵀ(x ⊞ δ) m_n): the innovation at x is J δ.
      auto nu = [&](const AttitudeState& truth) {
        return observe_heading(x.get<0>(), truth.get<0>().conjugate() * (x.get<0>() * mag), 0.0).innovation;
      };
      EXPECT_NEAR((nu(xp) - nu(xm)) / (2 * h), o.J(i), 1e-7) << "heading J column " << i;
    }
  }
  // TRIAD: a known attitude seen through gravity and a field with 0.1 rad declination.
  const Quat truth = so3::exp<double>(Vec3(0.2, -0.1, 2.0));
  const Vec3 field_n(0.2 * std::cos(0.1), 0.2 * std::sin(0.1), 0.45);
  const Vec3 accel = truth.conjugate() * Vec3(0, 0, -9.81), m_b = truth.conjugate() * field_n;
  const std::optional<Quat> q = attitude_from_accel_mag(accel, &m_b, 0.1);
  ASSERT_TRUE(q.has_value());
  EXPECT_LT(so3::log<double>(Quat(truth.conjugate() * *q)).norm(), 1e-12);
  EXPECT_FALSE(attitude_from_accel_mag(Vec3::Zero(), &m_b).has_value());
}

}  // namespace test_kalman_ahrs
}  // namespace uavkf::nav
