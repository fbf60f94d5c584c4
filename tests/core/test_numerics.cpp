// Covariance numerics and chi-square quantiles against tabulated values.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>

#include "test_support.hpp"

#include "uavkf/core/chi_square.hpp"
#include "uavkf/core/numerics.hpp"

namespace uavkf {
namespace test_numerics {

TEST(Numerics, SymmetrizeAveragesWithTranspose) {
  Mat<3, 3> P = test::randn_mat<3, 3>();
  const Mat<3, 3> expected = 0.5 * (P + P.transpose());
  symmetrize(P);
  EXPECT_EQ(P, expected);
}

TEST(Numerics, CheckedLltRejectsIndefiniteAndNonFinite) {
  Eigen::LLT<Mat<2, 2>> llt;
  EXPECT_TRUE(factor_llt(Mat<2, 2>(Mat<2, 2>::Identity()), llt));
  Mat<2, 2> indefinite;
  indefinite << 1.0, 2.0, 2.0, 1.0;
  EXPECT_FALSE(factor_llt(indefinite, llt));
  Mat<2, 2> with_nan = Mat<2, 2>::Identity();
  with_nan(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(factor_llt(with_nan, llt));
  EXPECT_FALSE(factor_llt(Mat<2, 2>(Mat<2, 2>::Zero()), llt));
}

TEST(Numerics, PsdCheckAcceptsSingularAndRejectsNegative) {
  Mat<3, 3> singular = Mat<3, 3>::Zero();
  singular(0, 0) = 2.0;
  EXPECT_TRUE(is_symmetric_psd(singular));
  Mat<3, 3> negative = Mat<3, 3>::Identity();
  negative(2, 2) = -1e-3;
  EXPECT_FALSE(is_symmetric_psd(negative));
  Mat<3, 3> asymmetric = Mat<3, 3>::Identity();
  asymmetric(0, 1) = 0.1;
  EXPECT_FALSE(is_symmetric_psd(asymmetric));
}

TEST(Numerics, PsdSqrtReproducesSingularMatrix) {
  Mat<4, 4> A = Mat<4, 4>::Zero();
  const Mat<4, 2> B = test::randn_mat<4, 2>();
  A = B * B.transpose();  // rank 2
  Mat<4, 4> F;
  ASSERT_TRUE(psd_sqrt(A, F));
  EXPECT_LT(test::max_abs_diff(F * F.transpose(), A), 1e-12);
}

TEST(Numerics, CholeskyRankOneUpdateAndDowndateMatchRefactorisation) {
  for (int trial = 0; trial < 20; ++trial) {
    const Mat<5, 5> P = test::random_spd<5>();
    const Vec<5> v = 0.3 * test::randn<5>();
    Mat<5, 5> L = P.llt().matrixL();
    ASSERT_TRUE(cholupdate(L, v, +1.0));
    EXPECT_LT(test::max_abs_diff(L * L.transpose(), Mat<5, 5>(P + v * v.transpose())), 1e-12);
    ASSERT_TRUE(cholupdate(L, v, -1.0));
    EXPECT_LT(test::max_abs_diff(L * L.transpose(), P), 1e-12);
  }
}

TEST(Numerics, CholeskyDowndateThatWouldLosePositivityFailsAndLeavesFactor) {
  Mat<2, 2> L = Mat<2, 2>::Identity();
  const Mat<2, 2> before = L;
  EXPECT_FALSE(cholupdate(L, Vec<2>(0.5, 1.5), -1.0));  // I − v vᵀ is indefinite
  EXPECT_EQ(L, before);
}

// The hand-written fixed-size LDLᵀ against Eigen's LLT: S⁻¹ B and the whitening agree to
// rounding (1e-12 on O(1) entries of a well-conditioned SPD matrix), fixed and Dynamic.
template <int M>
void expect_ldlt_matches_eigen(int m) {
  const Mat<M, M> S = test::random_spd<M>(m);
  const Mat<M, 3> B = test::randn_mat<M, 3>(m, 3);
  LdltFactor<M> f;
  ASSERT_TRUE(ldlt_factor(S, f));
  const Eigen::LLT<Mat<M, M>> llt(S);
  EXPECT_LT(test::max_abs_diff(Mat<M, 3>(ldlt_solve(f, B)), Mat<M, 3>(llt.solve(B))), 1e-12);
  Mat<M, 3> Wb = B;
  whiten(f, Wb);  // ‖D^-½ L⁻¹ b‖² = bᵀ S⁻¹ b column by column
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(Wb.col(j).squaredNorm(), B.col(j).dot(llt.solve(Vec<M>(B.col(j)))), 1e-12);
}

TEST(Numerics, LdltFactorMatchesEigenAndRefusesWhatIsNotPositiveDefinite) {
  expect_ldlt_matches_eigen<1>(1);
  expect_ldlt_matches_eigen<2>(2);
  expect_ldlt_matches_eigen<3>(3);
  expect_ldlt_matches_eigen<6>(6);
  expect_ldlt_matches_eigen<Dynamic>(4);
  LdltFactor<2> f;
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{1.0, 2.0}, {2.0, 1.0}}, f));  // indefinite
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{1.0, 0.0}, {0.0, 0.0}}, f));  // singular
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{nan, 0.0}, {0.0, 1.0}}, f));
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{1.0, 0.0}, {nan, 1.0}}, f));  // NaN below the diagonal
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{inf, 0.0}, {0.0, 1.0}}, f));
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{1.0, 0.0}, {inf, 1.0}}, f));
  EXPECT_FALSE(ldlt_factor(Mat<2, 2>{{1e-310, 0.0}, {0.0, 1.0}}, f));  // a subnormal pivot: 1/d = inf
}

// The hand-written Cholesky factor of the sigma points against Eigen's, 1e-12 on O(1) entries.
TEST(Numerics, CholeskyLowerMatchesEigenAndRefusesWhatIsNotPositiveDefinite) {
  const Mat<6, 6> P = test::random_spd<6>();
  Mat<6, 6> L;
  ASSERT_TRUE(cholesky_lower(P, L));
  EXPECT_LT(test::max_abs_diff(L, Mat<6, 6>(P.llt().matrixL())), 1e-12);
  MatX Ld;
  ASSERT_TRUE(cholesky_lower(MatX(P), Ld));
  EXPECT_LT(test::max_abs_diff(MatX(L), Ld), 1e-300);  // the same loop
  Mat<2, 2> L2;
  EXPECT_FALSE(cholesky_lower(Mat<2, 2>{{1.0, 2.0}, {2.0, 1.0}}, L2));
  EXPECT_FALSE(cholesky_lower(Mat<2, 2>{{1.0, 0.0}, {std::numeric_limits<double>::quiet_NaN(), 1.0}}, L2));
}

// Reference values: NIST/SEMATECH e-Handbook, table 1.3.6.7.4 (critical values of chi-square).
TEST(ChiSquare, QuantilesMatchTabulatedValues) {
  struct Row {
    double p, dof, value;
  };
  for (const Row& r : {Row{0.95, 1, 3.841}, Row{0.95, 2, 5.991}, Row{0.95, 3, 7.815}, Row{0.95, 4, 9.488},
                       Row{0.95, 6, 12.592}, Row{0.95, 10, 18.307}, Row{0.99, 2, 9.210},
                       Row{0.975, 4, 11.143}, Row{0.025, 4, 0.484}, Row{0.05, 100, 77.929}}) {
    EXPECT_NEAR(chi_square_quantile(r.p, r.dof), r.value, 1e-3) << r.p << " " << r.dof;
  }
  EXPECT_NEAR(chi_square_cdf(chi_square_quantile(0.3, 7.0), 7.0), 0.3, 1e-12);
}

TEST(ChiSquare, AverageIntervalMatchesWilsonHilferty) {
  // 100 runs of a 2-dof statistic: chi-square(200)/100. Wilson–Hilferty (1931):
  // χ²_p(k) ≈ k (1 − 2/(9k) + z_p √(2/(9k)))³, accurate to ~1e-3 relative at k = 200.
  const auto wh = [](double k, double z) {
    const double c = 2.0 / (9.0 * k);
    return k * std::pow(1.0 - c + z * std::sqrt(c), 3);
  };
  const auto i = average_chi_square_interval(0.95, 2, 100);
  EXPECT_NEAR(i.lower, wh(200, -1.959964) / 100, 2e-3);
  EXPECT_NEAR(i.upper, wh(200, 1.959964) / 100, 2e-3);
  EXPECT_NEAR(i.lower, 1.627, 1e-3);
  EXPECT_NEAR(i.upper, 2.411, 1e-3);
}

// The header-only functions against Boost.Math's (an independent implementation, test-only):
// relative 1e-12 — the series and fraction converge to 1e-16 per term, lgamma and the
// logarithms add a few ulp, and the quantile's Newton iteration stops at 4 ulp of x.
TEST(ChiSquare, AgreesWithBoostMath) {
  for (double dof : {0.5, 1.0, 2.0, 3.0, 7.0, 24.0, 100.0, 2400.0}) {
    const boost::math::chi_squared_distribution<double> chi2(dof);
    for (double p : {1e-300, 1e-23, 1e-9, 0.001, 0.025, 0.3, 0.5, 0.7, 0.975, 0.999999}) {
      const double x = boost::math::quantile(chi2, p);  // 0 where it underflows (p = 1e-300, dof 1)
      EXPECT_NEAR(chi_square_quantile(p, dof), x, 1e-12 * x) << "p " << p << " dof " << dof;
      if (x == 0.0) continue;
      const double xu = boost::math::quantile(boost::math::complement(chi2, p));
      EXPECT_NEAR(chi_square_upper_quantile(p, dof), xu, 1e-12 * xu) << "q " << p << " dof " << dof;
      const double cdf = boost::math::cdf(chi2, x);
      EXPECT_NEAR(chi_square_cdf(x, dof), cdf, 1e-12 * cdf) << "x " << x << " dof " << dof;
      const double tail = boost::math::cdf(boost::math::complement(chi2, xu));
      EXPECT_NEAR(chi_square_upper_tail(xu, dof), tail, 1e-12 * tail) << "x " << xu << " dof " << dof;
    }
  }
  EXPECT_NEAR(chi_square_upper_tail(100.0, 1.0), 1.523971e-23, 1e-28);
}

TEST(ChiSquare, InvalidArgumentsThrow) {
  EXPECT_THROW(chi_square_quantile(1.5, 2.0), std::domain_error);
  EXPECT_THROW(chi_square_quantile(0.5, 0.0), std::domain_error);
}

}  // namespace test_numerics
}  // namespace uavkf
