// Invariants written once and run over every filter (filter_cases.hpp).
#include "filters/filter_cases.hpp"

namespace uavkf {
namespace test_filter_properties {

template <class C>
class FilterProperties : public test::FilterTest<C> {};
TYPED_TEST_SUITE(FilterProperties, test::FilterCases, test::CaseNames);

TYPED_TEST(FilterProperties, CovarianceStaysSymmetricPsdOverALongRun) {
  std::mt19937_64 g(7);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int k = 0; k < 500; ++k) {
    ASSERT_EQ(this->filter.predict(this->belief, 0.1), Status::Accepted);
    typename TestFixture::Z z = this->z;
    z(0) += noise(g);
    z(1) += noise(g);
    ASSERT_EQ(this->filter.update(this->belief, this->h, z, this->r).status, Status::Accepted);
    ASSERT_TRUE(test::IsSymmetricPsd(this->belief.covariance())) << "step " << k;
  }
}

TYPED_TEST(FilterProperties, ZeroTimeStepPredictChangesNothing) {
  const auto before = this->belief;
  ASSERT_EQ(this->filter.predict(this->belief, 0.0), Status::Accepted);
  // The UKF reconstructs the mean and covariance from sigma points: equal up to rounding.
  EXPECT_LT(test::max_abs_diff(this->belief.mean, before.mean), 1e-12);
  EXPECT_LT(test::max_abs_diff(this->belief.covariance(), before.covariance()), 1e-12);
}

TYPED_TEST(FilterProperties, UpdateReducesUncertaintyAndReportsMoments) {
  const auto before = this->belief;
  const auto report = this->filter.update(this->belief, this->h, this->z, this->r);
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_EQ(report.iterations, 1);
  EXPECT_DOUBLE_EQ(report.weight, 1.0);
  // S = H P Hᵀ + R and NIS = νᵀ S⁻¹ ν for this linear measurement.
  const Mat<2, 4> H = PositionMeasurement<2>{}.H();
  const Mat<4, 4> P = before.covariance();
  const Mat<2, 2> S = H * P * H.transpose() + Mat<2, 2>(this->r);
  const Vec<2> nu = Vec<2>(this->z) - H * Vec<4>(before.mean);
  EXPECT_LT(test::max_abs_diff(Mat<2, 2>(report.S), S), 1e-12);
  EXPECT_NEAR(report.nis, nu.dot(S.llt().solve(nu)), 1e-12);
  const Mat<4, 4> dP = P - this->belief.covariance();
  EXPECT_TRUE(test::IsSymmetricPsd(dP));  // information never decreases
}

TYPED_TEST(FilterProperties, GateRejectsTwentySigmaOutlierAndKeepsBelief) {
  const auto before = this->belief;
  typename TestFixture::Z z = this->z;
  z(0) += 20.0 * std::sqrt(this->belief.covariance()(0, 0) + 0.25);
  ChiSquareGate gate(0.9973);
  const auto report = this->filter.update(this->belief, this->h, z, this->r, gate);
  EXPECT_EQ(report.status, Status::GatedOut);
  EXPECT_GT(report.nis, chi_square_quantile(0.9973, 2.0));
  EXPECT_EQ(report.weight, 0.0);
  EXPECT_EQ(this->belief.mean, before.mean);
  EXPECT_EQ(this->belief.covariance(), before.covariance());
  // A consistent measurement passes the same gate.
  EXPECT_EQ(this->filter.update(this->belief, this->h, this->z, this->r, gate).status, Status::Accepted);
}

TYPED_TEST(FilterProperties, SequentialUpdateGatesRowByRowAndReportsEachRow) {
  // Row 1 carries a 30σ outlier, row 0 is consistent (R diagonal, so whitened rows are axes).
  typename TestFixture::Z z = this->z;
  z(1) += 30.0 * std::sqrt(this->belief.covariance()(1, 1) + 0.25);
  ChiSquareGate gate(0.9973);
  const auto before = this->belief;
  const auto report = this->filter.update_sequential(this->belief, this->h, z, this->r, gate);
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_EQ(report.fused, 1);
  EXPECT_EQ(report.row_status[0], Status::Accepted);
  EXPECT_EQ(report.row_status[1], Status::GatedOut);
  EXPECT_LT(report.nis(0), chi_square_quantile(0.9973, 1.0));
  EXPECT_GT(report.nis(1), chi_square_quantile(0.9973, 1.0));
  EXPECT_EQ(report.weight(0), 1.0);
  EXPECT_EQ(report.weight(1), 0.0);
  // Fusing row 0 alone equals a batch update with the 1-D x-position model.
  const LinearObservation<1, 4> x_only{PositionMeasurement<2>{}.H().topRows<1>()};
  Gaussian<Vec<4>> reference{Vec<4>(before.mean), Mat<4, 4>(before.covariance())};
  ASSERT_EQ(Kf{ConstantVelocity<2>{}}.update(reference, x_only, Vec<1>(z(0)), Mat<1, 1>(0.25)).status,
            Status::Accepted);
  EXPECT_LT(test::max_abs_diff(Vec<4>(this->belief.mean), reference.mean), 1e-12);
  EXPECT_LT(test::max_abs_diff(Mat<4, 4>(this->belief.covariance()), reference.cov), 1e-12);
}

TYPED_TEST(FilterProperties, SequentialUpdateEqualsBatchUpdate) {
  Mat<2, 2> R;
  R << 0.3, 0.1, 0.1, 0.2;  // correlated: exercises the decorrelation
  auto batch = this->belief;
  auto sequential = this->belief;
  const typename TestFixture::R r(R);
  ASSERT_EQ(this->filter.update(batch, this->h, this->z, r).status, Status::Accepted);
  const auto report = this->filter.update_sequential(sequential, this->h, this->z, r);
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_EQ(report.fused, 2);
  EXPECT_LT(test::max_abs_diff(sequential.mean, batch.mean), 1e-12);
  EXPECT_LT(test::max_abs_diff(sequential.covariance(), batch.covariance()), 1e-12);
}

}  // namespace test_filter_properties
}  // namespace uavkf
