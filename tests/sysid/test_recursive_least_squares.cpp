// Recursive least squares on the library's KF (sysid/recursive_least_squares.hpp) against the
// batch solution, and the thrust-stand fit on the real Crazyflie 2.1 sweep.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "uavkf/filters/robust/chi_square_gate.hpp"
#include "uavkf/io/thrust_stand_csv.hpp"
#include "uavkf/sysid/recursive_least_squares.hpp"
#include "uavkf/sysid/thrust_stand_fit.hpp"

namespace uavkf::sysid {
namespace test_recursive_least_squares {

// GIVEN 200 rows y = φᵀθ + v of a 3-parameter model and a prior N(θ₀, P₀) WHEN fused one by
// one by RLS THEN the estimate and covariance equal the batch Gauss–Markov solution
// (P₀⁻¹ + ΦᵀΦ/σ²)⁻¹ (P₀⁻¹θ₀ + Φᵀy/σ²) to 1e-9 relative (a few hundred rank-one updates in double;
// the batch one is one 3×3 solve).
TEST(RecursiveLeastSquares, EqualsTheBatchSolution) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  const Vec<3> theta(0.5, -2.0, 3.0);
  const double sigma = 0.3;
  const Gaussian<Vec<3>> prior{Vec<3>(0.0, 0.0, 1.0), Vec<3>(4.0, 9.0, 1.0).asDiagonal()};
  RecursiveLeastSquares<3> rls(prior);
  Mat<3, 3> info = prior.cov.inverse();
  Vec<3> rhs = info * prior.mean;
  for (int k = 0; k < 200; ++k) {
    const Vec<3> phi(n01(rng), 1.0, std::sin(0.1 * k));
    const double y = phi.dot(theta) + sigma * n01(rng);
    ASSERT_EQ(rls.add(phi, y, sigma).status, Status::Accepted);
    info += phi * phi.transpose() / (sigma * sigma);
    rhs += phi * y / (sigma * sigma);
  }
  const Mat<3, 3> cov = info.inverse();
  const Vec<3> mean = cov * rhs;
  EXPECT_LT((rls.estimate() - mean).norm(), 1e-9 * mean.norm());
  EXPECT_LT((rls.belief().cov - cov).norm(), 1e-9 * cov.norm());
  EXPECT_LT(((rls.estimate() - theta).array() / rls.belief().cov.diagonal().array().sqrt()).abs().maxCoeff(),
            4.0);
}

// GIVEN rows with NaN or a non-positive σ WHEN added THEN each is InvalidInput and θ stays.
TEST(RecursiveLeastSquares, BadRowsAreRefusedAndLeaveTheEstimate) {
  RecursiveLeastSquares<2> rls(Gaussian<Vec<2>>{Vec<2>(1.0, 2.0), Mat<2, 2>::Identity()});
  EXPECT_EQ(rls.add(Vec<2>(NAN, 1.0), 1.0, 1.0).status, Status::InvalidInput);
  EXPECT_EQ(rls.add(Vec<2>(1.0, 1.0), INFINITY, 1.0).status, Status::InvalidInput);
  EXPECT_EQ(rls.add(Vec<2>(1.0, 1.0), 1.0, 0.0).status, Status::InvalidInput);
  EXPECT_EQ(rls.estimate(), Vec<2>(1.0, 2.0));
  EXPECT_EQ(rls.belief().cov, (Mat<2, 2>::Identity()));
}

// GIVEN a parameter that steps from 1 to 2 halfway WHEN estimated with a random walk (the
// forgetting of old rows) and without THEN the random-walk RLS follows the step (within 0.1
// after 200 rows) while the constant one averages both halves; and a gate (a correction
// policy of the kernel) rejects a 50σ outlier row.
TEST(RecursiveLeastSquares, RandomWalkTracksAChangeAndAPolicyGatesOutliers) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  const Gaussian<Vec<1>> prior{Vec<1>::Zero(), Mat<1, 1>(100.0)};
  RecursiveLeastSquares<1> constant(prior), drifting(prior, Mat<1, 1>(1e-3));
  for (int k = 0; k < 400; ++k) {
    const double theta = k < 200 ? 1.0 : 2.0;
    const double y = theta + 0.1 * n01(rng);
    ASSERT_EQ(constant.add(Vec<1>(1.0), y, 0.1).status, Status::Accepted);
    ASSERT_EQ(drifting.add(Vec<1>(1.0), y, 0.1).status, Status::Accepted);
  }
  EXPECT_NEAR(drifting.estimate()(0), 2.0, 0.1);
  EXPECT_NEAR(constant.estimate()(0), 1.5, 0.05);
  ChiSquareGate gate(GateOptions{.probability = 0.999});
  EXPECT_EQ(drifting.add(Vec<1>(1.0), 2.0 + 50.0 * 0.1, 0.1, gate).status, Status::GatedOut);
  EXPECT_NEAR(drifting.estimate()(0), 2.0, 0.1);
}

// GIVEN the Crazyflie 2.1 stock-propeller sweep (../shared/data/crazyflie_thrust_stand) WHEN
// fitted THEN the rotors' thrust coefficient is 2.0–2.3e-8 N/(rad/s)² (a fit through the origin
// gives 2.02e-8; with the load cell's zero offset 2.14e-8), the sweep's rising and falling
// halves agree within 10% (measured: 3.7%), the thrust residual RMS is below 0.015 N (measured
// 0.0116 N, 1.2 gf: the ω² law and the load cell), and the power and
// speed maps are positive.
TEST(ThrustStandFit, CrazyflieSweepGivesTheThrustCoefficient) {
  const std::filesystem::path file = std::filesystem::path(UAVKF_THRUST_STAND_DIR) / "cf2.1-stock-prop.csv";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "no thrust-stand data at " << file;
  const ThrustStandSweep sweep = io::read_thrust_stand_csv(file);
  ASSERT_EQ(sweep.samples.size(), 2573u);
  const ThrustStandFit f = fit_thrust_stand(sweep.samples);
  std::printf("k_T %.4e ± %.2e N/(rad/s)^2, offset %.4f N, residual %.4f N; k_Q/eta %.3e W/(rad/s)^3\n",
              f.k_thrust.estimate, f.k_thrust.sigma, f.thrust_offset_n.estimate, f.thrust_residual_rms_n,
              f.k_power.estimate);
  EXPECT_GT(f.k_thrust.estimate, 2.0e-8);
  EXPECT_LT(f.k_thrust.estimate, 2.3e-8);
  EXPECT_LT(f.thrust_residual_rms_n, 0.015);
  EXPECT_GT(f.k_power.estimate, 0.0);
  EXPECT_GT(f.speed_per_pwm.estimate, 0.0);
  const auto [up, down] = split_at_peak_pwm(sweep.samples);
  ASSERT_GT(down.size(), 2u);
  const double rising = fit_thrust_stand(up).k_thrust.estimate;
  const double falling = fit_thrust_stand(down).k_thrust.estimate;
  std::printf("rising half %.4e, falling half %.4e\n", rising, falling);
  EXPECT_LT(std::abs(rising - falling), 0.1 * f.k_thrust.estimate);
}

// GIVEN malformed thrust-stand files WHEN read THEN the error names the file, the line and the
// field.
TEST(ThrustStandCsv, MalformedFilesNameTheLineAndField) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "uavkf_thrust_stand_test";
  std::filesystem::create_directories(dir);
  const auto error_for = [&](const std::string& text) -> std::string {
    const std::filesystem::path f = dir / "stand.csv";
    std::FILE* out = std::fopen(f.c_str(), "w");
    std::fputs(text.c_str(), out);
    std::fclose(out);
    try {
      io::read_thrust_stand_csv(f);
    } catch (const io::FormatError& e) {
      return e.what();
    }
    return "";
  };
  const std::string h = std::string(io::kThrustStandHeader) + "\n";
  EXPECT_NE(error_for(h + "1,0,3.9,0,0,0,x,3.8,0.2,0.8\n").find("stand.csv:2: rpm4: 'x' is not a number"),
            std::string::npos);
  EXPECT_NE(error_for(h + "1,70000,3.9,0,0,0,0,3.8,0.2,0.8\n").find("stand.csv:2: pwm"), std::string::npos);
  EXPECT_NE(error_for(h).find("stand.csv:2: no rows"), std::string::npos);
  EXPECT_NE(error_for("weight,pwm\n").find("stand.csv:1: header"), std::string::npos);
  EXPECT_NE(error_for(h + "1,0,3.9,0,0,0\n").find("stand.csv:2: 6 fields, expected 10"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace test_recursive_least_squares
}  // namespace uavkf::sysid
