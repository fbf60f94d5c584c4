// The two-stage KF is the augmented-state KF's covariance factored (filters/two_stage_kf.hpp),
// so on any linear system with a random-walk bias the two must agree: here to 1e-9 over 60
// steps of a time-varying system with a bias in the dynamics and in the measurement (the
// factorisation's solves add rounding of order cond(P_γ)·ε ≈ 1e-12 a step; 1e-9 leaves room
// for its growth and nothing for an error in an equation, which shows at 1e-2).
#include <random>

#include "test_support.hpp"
#include "uavkf/core.hpp"
#include "uavkf/filters/kf.hpp"
#include "uavkf/filters/two_stage_kf.hpp"
#include "uavkf/models/linear.hpp"

namespace uavkf {
namespace test_two_stage_kf {

constexpr int NX = 3, NG = 2, M = 2, NA = NX + NG;
using TwoStage = TwoStageKf<NX, NG>;
using Belief = TwoStageBelief<NX, NG>;

struct Step {
  Mat<NX, NX> A;
  Vec<NX> u;
  Mat<NX, NG> F;
  Mat<M, NX> H;
  Mat<M, NG> C;
  Vec<M> z;
};

TEST(TwoStageKf, GivenABiasedLinearSystemWhenFilteredThenItEqualsTheAugmentedStateKf) {
  // GIVEN a time-varying system whose bias enters both the dynamics and the measurement
  const Mat<NX, NX> Qx = test::random_spd<NX>(NX, 0.05);
  const Mat<NG, NG> Qg = test::random_spd<NG>(NG, 0.01);
  const Mat<M, M> R = test::random_spd<M>(M, 0.3);
  std::mt19937_64 g(5);
  std::vector<Step> steps;
  Vec<NX> x = test::randn<NX>();
  Vec<NG> gamma = test::randn<NG>();
  for (int k = 0; k < 60; ++k) {
    Step s;
    s.A = Mat<NX, NX>::Identity() + 0.1 * test::randn_mat<NX, NX>();
    s.u = 0.1 * test::randn<NX>();
    s.F = test::randn_mat<NX, NG>();
    s.H = test::randn_mat<M, NX>();
    s.C = k % 3 == 0 ? Mat<M, NG>::Zero() : test::randn_mat<M, NG>();
    x = test::sample<NX>(Vec<NX>(s.A * x + s.u + s.F * gamma), Qx, g);
    gamma = test::sample<NG>(gamma, Qg, g);
    s.z = test::sample<M>(Vec<M>(s.H * x + s.C * gamma), R, g);
    steps.push_back(s);
  }
  Gaussian<Vec<NA>> augmented{test::randn<NA>(), test::random_spd<NA>(NA, 2.0)};
  auto from = Belief::from_augmented(augmented.mean.head<NX>(), augmented.cov.topLeftCorner<NX, NX>(),
                                     augmented.mean.tail<NG>(), augmented.cov.bottomRightCorner<NG, NG>(),
                                     augmented.cov.topRightCorner<NX, NG>());
  ASSERT_TRUE(from);
  TwoStageBelief<NX, NG> two_stage = *from;

  // WHEN both filter the same measurements
  Kf<LinearProcess<NA>> kf(LinearProcess<NA>{Mat<NA, NA>::Identity(), Mat<NA, NA>::Zero()});
  kf.model.noise.topLeftCorner<NX, NX>() = Qx;
  kf.model.noise.bottomRightCorner<NG, NG>() = Qg;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const Step& s = steps[k];
    kf.model.transition.topLeftCorner<NX, NX>() = s.A;
    kf.model.transition.topRightCorner<NX, NG>() = s.F;
    ASSERT_EQ(kf.predict(augmented, 1.0), Status::Accepted);
    augmented.mean.head<NX>() += s.u;  // the known input: exact on the mean
    LinearObservation<M, NA> h{Mat<M, NA>::Zero()};
    h.matrix << s.H, s.C;
    const UpdateReport<M> ra = kf.update(augmented, h, s.z, R);
    ASSERT_EQ(TwoStage::predict(two_stage, s.A, s.u, s.F, Qx, Qg), Status::Accepted);
    const UpdateReport<M> rt = TwoStage::update<M>(two_stage, s.H, s.C, s.z, R);

    // THEN the means, covariances and innovations agree at every step
    ASSERT_EQ(rt.status, Status::Accepted);
    EXPECT_LT(test::max_abs_diff(rt.innovation, ra.innovation), 1e-9) << "step " << k;
    EXPECT_NEAR(rt.nis, ra.nis, 1e-9 * (1.0 + ra.nis)) << "step " << k;
    EXPECT_LT(test::max_abs_diff(two_stage.x(), augmented.mean.head<NX>()), 1e-9) << "step " << k;
    EXPECT_LT(test::max_abs_diff(two_stage.gamma, augmented.mean.tail<NG>()), 1e-9) << "step " << k;
    EXPECT_LT(test::max_abs_diff(two_stage.P_xx(), augmented.cov.topLeftCorner<NX, NX>()), 1e-9)
        << "step " << k;
    EXPECT_LT(test::max_abs_diff(two_stage.P_gamma, augmented.cov.bottomRightCorner<NG, NG>()), 1e-9)
        << "step " << k;
    EXPECT_LT(test::max_abs_diff(two_stage.P_xgamma(), augmented.cov.topRightCorner<NX, NG>()), 1e-9)
        << "step " << k;
  }
}

TEST(TwoStageKf, GivenAnInvalidMeasurementWhenUpdatedThenTheBeliefIsUntouched) {
  // GIVEN a belief
  TwoStageBelief<NX, NG> b;
  b.x_bar = test::randn<NX>();
  const TwoStageBelief<NX, NG> before = b;
  const Mat<M, NX> H = test::randn_mat<M, NX>();
  const Mat<M, NG> C = test::randn_mat<M, NG>();
  // WHEN a NaN measurement, then a non-PD noise, arrive
  const UpdateReport<M> nan = TwoStage::update<M>(b, H, C, Vec<M>(NAN, 0.0), Mat<M, M>::Identity());
  const UpdateReport<M> bad_r = TwoStage::update<M>(b, H, C, Vec<M>::Zero(), -10.0 * Mat<M, M>::Identity());
  // THEN both are refused with their status and the belief is unchanged
  EXPECT_EQ(nan.status, Status::InvalidInput);
  EXPECT_EQ(bad_r.status, Status::NumericalFailure);
  EXPECT_EQ(b.x_bar, before.x_bar);
  EXPECT_EQ(b.P_bar, before.P_bar);
  EXPECT_EQ(b.P_gamma, before.P_gamma);
  EXPECT_EQ(b.V, before.V);
  // AND a bias covariance that is not positive definite gives no belief
  EXPECT_FALSE(Belief::from_augmented(Vec<NX>::Zero(), Mat<NX, NX>::Identity(), Vec<NG>::Zero(),
                                      -Mat<NG, NG>::Identity(), Mat<NX, NG>::Zero()));
}

}  // namespace test_two_stage_kf
}  // namespace uavkf
