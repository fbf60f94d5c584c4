// In-flight alignment from a large heading error without a magnetometer: the Gaussian sum
// of six adaptive UKF INS filters (nav/heading_alignment.hpp) against a single filter, on
// the quadrotor simulator's figure-eight with GNSS and baro (25 s: six UKFs under ASan are
// the suite's slowest test).
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "uavkf/nav/heading_alignment.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::nav {
namespace test_heading_alignment {

constexpr double kDeg = std::numbers::pi / 180.0;

FlightLog figure_eight(std::uint64_t seed) {
  sim::SimulationConfig c;
  c.trajectory = sim::FigureEight{Vec<3>{0.0, 0.0, -2.0}, 4.0, 15.0};
  c.initial.p_n = Vec<3>{0.0, 0.0, -2.0};
  c.duration_s = 25.0;
  c.seed = seed;
  c.wind.mean_n_mps = Vec<3>{3.0, 0.0, 0.0};
  c.flow.enabled = c.range.enabled = false;
  return sim::simulate(c);
}

// The heading error (rad, about the vertical) of an attitude estimate.
double heading_error(const Eigen::Quaterniond& truth, const Eigen::Quaterniond& estimate) {
  const Vec<3> e_b = so3::log<double>(Eigen::Quaterniond(truth.conjugate() * estimate));
  return std::abs((truth * e_b).z());
}

struct Convergence {
  double first_within_2deg_s = NAN;  ///< first time the heading error is below 2°
  double fraction_within_2deg_after_10s = 0.0;
  double final_error_deg = NAN;
};

// Runs `estimator` (with predict, fuse(GnssSample), fuse(BaroSample) and `attitude()`) over the log.
template <class Estimator, class Attitude>
Convergence fly(const FlightLog& log, Estimator& est, Attitude attitude) {
  Convergence c;
  std::size_t g = 0, b = 0, t = 0;
  int after = 0, within = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    EXPECT_EQ(est.predict(s), Status::Accepted);
    for (; g < log.gnss.size() && log.gnss[g].t_s <= s.t_s + 1e-9; ++g) est.fuse(log.gnss[g]);
    for (; b < log.baro.size() && log.baro[b].t_s <= s.t_s + 1e-9; ++b) est.fuse(log.baro[b]);
    while (t + 1 < log.truth.size() && log.truth[t].t_s < s.t_s - 1e-9) ++t;
    if (std::abs(log.truth[t].t_s - s.t_s) > 1e-9) continue;
    const double e = heading_error(log.truth[t].q_nb, attitude(est)) / kDeg;
    if (e < 2.0 && std::isnan(c.first_within_2deg_s)) c.first_within_2deg_s = s.t_s;
    if (s.t_s >= 10.0) ++after, within += e < 2.0;
    c.final_error_deg = e;
  }
  c.fraction_within_2deg_after_10s = static_cast<double>(within) / after;
  return c;
}

Eigen::Quaterniond yawed(const Eigen::Quaterniond& q, double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Vec<3>::UnitZ())) * q;
}

InsAids adaptive() {
  InsAids a;
  a.get<GnssAid>().params.accuracy_adaptive =
      true;  // the adaptive part of the AUKF: R learned from the innovations
  return a;
}

// GIVEN a heading error of 150°, 173° or −135° (none on the hypotheses' 60° grid; 150° is the
//       worst case, 30° from the nearest) and no magnetometer
// WHEN the six-hypothesis adaptive UKF bank flies the figure-eight with GNSS and baro
// THEN its best hypothesis is within 2° of the true heading within 5 s (measured 0.6, 1.4 and
//      3.8 s) and stays within 2° for ≥ 80% of the time after 10 s (87-100%) (without a magnetometer the
//      heading wanders by about 2° with the manoeuvre while the gyro's z bias is learned:
//      the same filter started at the true heading does the same), ending below 2°.
TEST(HeadingAlignment, AdaptiveUkfBankAlignsFromLargeHeadingErrors) {
  const FlightLog log = figure_eight(2);
  for (double error_deg : {150.0, 173.0, -135.0}) {
    HeadingAlignment<InsUkf> bank;  // its defaults learn the accuracy scale
    ASSERT_EQ(bank.initialise(yawed(log.truth[0].q_nb, error_deg * kDeg), log.gnss[0].p_n, 2.0),
              Status::Accepted);
    const Convergence c =
        fly(log, bank, [](const auto& b) { return b.best().belief().mean.template get<kAtt>(); });
    std::printf(
        "AUKF bank from %.0f deg: within 2 deg at %.2f s, %.0f%% of the time after 10 s, final %.2f deg, "
        "best weight %.3f\n",
        error_deg, c.first_within_2deg_s, 100.0 * c.fraction_within_2deg_after_10s, c.final_error_deg,
        bank.best_weight());
    EXPECT_LT(c.first_within_2deg_s, 5.0) << error_deg;
    EXPECT_GE(c.fraction_within_2deg_after_10s, 0.8) << error_deg;
    EXPECT_LT(c.final_error_deg, 2.0) << error_deg;
  }
}

// GIVEN the same flight and a 150° heading error
// WHEN a single filter starts with the largest heading σ each can take (EKF: π; UKF: π/4,
//      since its sigma points spread 4σ and wrap round beyond π)
// THEN neither is within 10° at the end of the 25 s (measured 53.0° and 27.6°): the reason for
//      the bank.
TEST(HeadingAlignment, SingleFiltersDoNotAlignFrom150Degrees) {
  const FlightLog log = figure_eight(2);
  const Eigen::Quaterniond q0 = yawed(log.truth[0].q_nb, 150.0 * kDeg);
  InsEkf ekf({}, adaptive());
  InsUkf ukf({}, adaptive());
  ASSERT_EQ(ekf.initialise(q0, std::numbers::pi, log.gnss[0].p_n, 2.0), Status::Accepted);
  ASSERT_EQ(ukf.initialise(q0, std::numbers::pi / 4.0, log.gnss[0].p_n, 2.0), Status::Accepted);
  auto attitude = [](const auto& f) { return f.belief().mean.template get<kAtt>(); };
  const Convergence e = fly(log, ekf, attitude), u = fly(log, ukf, attitude);
  std::printf("single filters from 150 deg: EKF final %.1f deg, UKF final %.1f deg\n", e.final_error_deg,
              u.final_error_deg);
  EXPECT_GT(e.final_error_deg, 10.0);
  EXPECT_GT(u.final_error_deg, 10.0);
}

}  // namespace test_heading_alignment
}  // namespace uavkf::nav
