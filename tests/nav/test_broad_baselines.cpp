// Golden test: the BROAD authors' published per-trial RMSEs of Madgwick (β = 0.12) and Mahony
// (k_P = 0.74, k_I = 0.0012), baseline_results/*.json, reproduced from the raw trials in
// ../shared/data/broad (skipped when absent).
//
// How the authors ran them (github.com/dlaidig/broad, example_code/process_data.py,
// broad_utils.py, madgwick_mahony.pyx): MadgwickAHRS.c and MahonyAHRS.c (x-io, 2011-2012,
// with the fast inverse square root replaced by 1/sqrtf), 9D, in float, with
// 1 / sampling_rate as the step, over every sample from the first; the state set from the
// first accelerometer and magnetometer sample (quatFromAccMag); the NWU output rotated into
// ENU; the error of eval/attitude_error.hpp. Here: nav::Madgwick with the C code's halved
// magnetic reference and nav::Mahony, in double, otherwise the same.
//
// Tolerance 0.005°. The largest difference measured is 0.00014° (Madgwick) and 0.0008°
// (Mahony), all of it float32 rounding: the same algorithm run in float matches the published
// numbers to 1e-6°. What it must catch is larger: one step of the authors' grid (β ± 0.01,
// k_P ± 0.02) moves a trial's total RMSE by 0.0096-0.33°, the paper's magnetic reference
// instead of the C code's by 0.066-3.1°.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/io/broad.hpp"
#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/nav/madgwick.hpp"
#include "uavkf/nav/mahony.hpp"

namespace uavkf::nav {
namespace test_broad_baselines {

namespace fs = std::filesystem;

constexpr double kToleranceDeg = 0.005;
const fs::path kDataDir = UAVKF_BROAD_DIR;

// broad_utils.quatFromAccMag: the rotation whose columns are x (the part of −mag normal to
// z), y = z × x and z (acc), normalised, taken as the C filters' sensor-to-NWU state. That
// is the true attitude only for one start pose (flat, a quarter turn in yaw), near which the
// BROAD trials start. It matters: from a correct start (TRIAD) Madgwick's RMSEs change by
// < 2e-4° (26-46 s of rest precede the first movement sample), Mahony's by up to 0.17° (its
// integral term keeps the bias it learned in the first transient).
Eigen::Quaterniond authors_initial_q_nb(const Vec<3>& acc, const Vec<3>& mag) {
  const Vec<3> z = acc, x = z.cross(-mag).cross(z), y = z.cross(x);
  Mat<3, 3> R;
  R << x.normalized(), y.normalized(), z.normalized();
  const Eigen::Quaterniond ned_from_nwu(0.0, 1.0, 0.0, 0.0);  // a half turn about north
  return ned_from_nwu * Eigen::Quaterniond(R);
}

template <class Filter>
eval::AttitudeRmse run(Filter filter, const io::BroadTrial& trial) {
  const FlightLog& log = trial.log;
  auto state = filter.state();
  state.q_nb = authors_initial_q_nb(log.imu[0].accel_mps2, log.mag[0].field_b_gauss);
  filter.set_state(state);
  std::vector<Eigen::Quaterniond> q_nb;
  q_nb.reserve(log.imu.size());
  for (std::size_t k = 0; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    filter.update(s.gyro_radps, s.accel_mps2, log.mag[k].field_b_gauss, s.dt_s);
    q_nb.push_back(filter.q_nb());
  }
  return eval::broad_attitude_rmse(q_nb, trial.log.truth, trial.movement);
}

fs::path baseline_file(const std::string& filter) {
  return kDataDir / "baseline_results" / ("results_" + filter + "_average_rmse.json");
}

// Runs `make_filter()` on every trial and compares with the published per-trial numbers.
template <class MakeFilter>
void compare_with_published(const std::string& name, MakeFilter make_filter) {
  const nlohmann::json published = nlohmann::json::parse(std::ifstream(baseline_file(name)));
  std::printf("%-46s %28s   %s\n", name.c_str(), "total / heading / incl. (deg)", "published");
  for (const fs::path& file : io::list_broad_trials(kDataDir)) {
    const io::BroadTrial trial = io::read_broad_trial(file);
    SCOPED_TRACE(trial.name);
    const nlohmann::json& p = published.at("trials").at(trial.name).at("tagp_parameters");
    const eval::AttitudeRmse r = run(make_filter(), trial);
    std::printf("%-46s %8.4f %8.4f %8.4f   %8.4f %8.4f %8.4f\n", trial.name.c_str(), r.total_rmse_deg,
                r.heading_rmse_deg, r.inclination_rmse_deg, p.at("total_rmse_deg").get<double>(),
                p.at("heading_rmse_deg").get<double>(), p.at("inclination_rmse_deg").get<double>());
    EXPECT_NEAR(r.total_rmse_deg, p.at("total_rmse_deg").get<double>(), kToleranceDeg);
    EXPECT_NEAR(r.heading_rmse_deg, p.at("heading_rmse_deg").get<double>(), kToleranceDeg);
    EXPECT_NEAR(r.inclination_rmse_deg, p.at("inclination_rmse_deg").get<double>(), kToleranceDeg);
  }
}

class BroadBaselines : public testing::Test {
 protected:
  void SetUp() override {
    if (!fs::is_directory(kDataDir) || io::list_broad_trials(kDataDir).empty() ||
        !fs::exists(baseline_file("madgwick")) || !fs::exists(baseline_file("mahony")))
      GTEST_SKIP() << "BROAD data not found in " << kDataDir
                   << " (trials and baseline_results/ from github.com/dlaidig/broad)";
  }
};

TEST_F(BroadBaselines, MadgwickWithTheOriginalCReferenceReproducesThePublishedRmse) {
  compare_with_published("madgwick", [] {
    return Madgwick({.beta = 0.12, .mag_reference = MadgwickMagReference::HalvedAsOriginalC});
  });
}

TEST_F(BroadBaselines, MahonyReproducesThePublishedRmse) {
  compare_with_published("mahony", [] { return Mahony({.kp = 0.74, .ki = 0.0012}); });
}

// The paper's reference is a different filter: the published numbers are the C code's.
TEST_F(BroadBaselines, ThePaperReferenceDoesNotReproduceThem) {
  const io::BroadTrial trial = io::read_broad_trial(io::list_broad_trials(kDataDir).front());
  const nlohmann::json published = nlohmann::json::parse(std::ifstream(baseline_file("madgwick")));
  const double total = published.at("trials").at(trial.name).at("tagp_parameters").at("total_rmse_deg");
  const eval::AttitudeRmse r = run(Madgwick({.beta = 0.12}), trial);
  EXPECT_GT(std::abs(r.total_rmse_deg - total), 10 * kToleranceDeg) << trial.name;
}

// The goal, measured: the MEKF with its one default parameter set (no per-trial
// tuning) averages a 9D total RMSE at least 40% below the published Madgwick (β = 0.12) over
// the same trials. Measured on the ten shared trials: 2.16° vs 4.48° (52% below). (6D is
// reported by `uavkf attitude-bench`.)
TEST_F(BroadBaselines, KalmanAhrsIsFortyPercentBelowThePublishedMadgwick) {
  const nlohmann::json published = nlohmann::json::parse(std::ifstream(baseline_file("madgwick")));
  double ours = 0.0, theirs = 0.0;
  int n = 0;
  for (const fs::path& file : io::list_broad_trials(kDataDir)) {
    const io::BroadTrial trial = io::read_broad_trial(file);
    std::vector<Eigen::Quaterniond> q;
    AttitudeMekf mekf;
    for (std::size_t k = 0; k < trial.log.imu.size(); ++k) {
      const ImuSample& s = trial.log.imu[k];
      ASSERT_EQ(mekf.update(s.gyro_radps, s.accel_mps2, &trial.log.mag[k].field_b_gauss, s.dt_s).status,
                Status::Accepted);
      q.push_back(mekf.attitude());
    }
    ours += eval::broad_attitude_rmse(q, trial.log.truth, trial.movement).total_rmse_deg;
    theirs += published.at("trials").at(trial.name).at("tagp_parameters").at("total_rmse_deg").get<double>();
    ++n;
  }
  std::printf("MEKF 9D total %.3f deg vs published Madgwick %.3f deg (%.0f%% below)\n", ours / n, theirs / n,
              100.0 * (1.0 - ours / theirs));
  EXPECT_LE(ours, 0.6 * theirs);
}

}  // namespace test_broad_baselines
}  // namespace uavkf::nav
