// Independent formulations must agree: on a linear model the EKF equals the KF to 1e-12 (the
// same algebra, rounding only), the UKF equals the KF to 1e-9 (sigma-point moments are exact
// for linear maps; the tolerance covers cancellation in the weighted sums, which grows as
// 1/α² for small α; the models are wrapped so that the UKF cannot see their matrices), a UKF
// given the matrices equals the KF to rounding, the SR-UKF equals the UKF to 1e-9 on a nonlinear model, the
// IEKF on a linear model equals the KF, and the measurement size may change from call to call.
#include <Eigen/Eigenvalues>

#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_filter_equivalence {

constexpr int N = 4;
constexpr int M = 2;

// A generic stable linear system with non-trivial coupling and correlated noises.
struct LinearProblem {
  LinearProcess<N> process;
  LinearObservation<M, N> observation;
  Mat<M, M> R;
  Gaussian<Vec<N>> prior;
  std::vector<Vec<M>> z;
};

LinearProblem make_linear_problem(int steps) {
  LinearProblem p;
  Mat<N, N> F = Mat<N, N>::Identity() + 0.1 * test::randn_mat<N, N>();
  F /= 1.05 * F.eigenvalues().cwiseAbs().maxCoeff();  // spectral radius < 1
  p.process = LinearProcess<N>{F, test::random_spd<N>(N, 0.05)};
  p.observation = LinearObservation<M, N>{test::randn_mat<M, N>()};
  p.R = test::random_spd<M>(M, 0.2);
  p.prior = {test::randn<N>(), test::random_spd<N>(N, 2.0)};
  std::mt19937_64 g(11);
  Vec<N> x = test::sample<N>(p.prior.mean, p.prior.cov, g);
  for (int k = 0; k < steps; ++k) {
    x = test::sample<N>(Vec<N>(F * x), p.process.noise, g);
    p.z.push_back(test::sample<M>(Vec<M>(p.observation.matrix * x), p.R, g));
  }
  return p;
}

template <class Filter, class Belief, class Observation = LinearObservation<M, N>>
std::vector<Gaussian<Vec<N>>> run(const Filter& f, Belief b, const LinearProblem& p,
                                  const Observation* h = nullptr) {
  std::vector<Gaussian<Vec<N>>> out;
  for (const Vec<M>& z : p.z) {
    EXPECT_EQ(f.predict(b, 1.0), Status::Accepted);
    Status status;
    if constexpr (std::is_same_v<Observation, LinearObservation<M, N>>) {
      status = f.update(b, p.observation, z, p.R).status;
    } else {
      status = f.update(b, *h, z, p.R).status;
    }
    EXPECT_EQ(status, Status::Accepted);
    out.push_back({b.mean, b.covariance()});
  }
  return out;
}

void expect_same(const std::vector<Gaussian<Vec<N>>>& a, const std::vector<Gaussian<Vec<N>>>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_LT(test::max_abs_diff(a[k].mean, b[k].mean), tol) << "step " << k;
    ASSERT_LT(test::max_abs_diff(a[k].cov, b[k].cov), tol) << "step " << k;
  }
}

TEST(Equivalence, EkfEqualsKfOnLinearModel) {
  const LinearProblem p = make_linear_problem(100);
  expect_same(run(Ekf{p.process}, p.prior, p), run(Kf{p.process}, p.prior, p), 1e-12);
}

TEST(Equivalence, IteratedEkfEqualsKfOnLinearModel) {
  const LinearProblem p = make_linear_problem(100);
  expect_same(run(Ekf{p.process, EkfOptions{.iterations = 5}}, p.prior, p), run(Kf{p.process}, p.prior, p),
              1e-12);
}

TEST(Equivalence, UkfEqualsKfOnLinearModelForEverySigmaScheme) {
  const LinearProblem p = make_linear_problem(100);
  const auto kf = run(Kf{p.process}, p.prior, p);
  // The models with their matrices hidden: the UKF takes its sigma points through them.
  const SigmaPointsOnlyProcess<LinearProcess<N>> f{p.process};
  const SigmaPointsOnlyMeasurement<LinearObservation<M, N>> h{p.observation};
  expect_same(run(Ukf{f}, p.prior, p, &h), kf, 1e-9);
  expect_same(run(Ukf{f, JulierSigmaPoints{}}, p.prior, p, &h), kf, 1e-9);
  // α = 1e-3 weighs the central point by 1 − 1/α² = −1e6 against the others' +5e5: each
  // moment cancels six digits, so rounding (1e-16) reaches ~1e-10 a step; 1e-8 over 100 steps.
  expect_same(run(Ukf{f, MerweScaledSigmaPoints{.alpha = 1e-3}}, p.prior, p, &h), kf, 1e-8);
}

// Given the matrices, the UKF takes the linear moments: the KF's to rounding, for any scheme.
TEST(Equivalence, UkfOfADeclaredLinearModelTakesItsMatrices) {
  const LinearProblem p = make_linear_problem(100);
  const auto kf = run(Kf{p.process}, p.prior, p);
  expect_same(run(Ukf{p.process}, p.prior, p), kf, 1e-12);
  expect_same(run(Ukf{p.process, MerweScaledSigmaPoints{.alpha = 1e-3}}, p.prior, p), kf, 1e-12);
}

TEST(Equivalence, SrUkfEqualsKfOnLinearModel) {
  const LinearProblem p = make_linear_problem(100);
  const SqrtGaussian<Vec<N>> prior{p.prior.mean, p.prior.cov.llt().matrixL()};
  const auto kf = run(Kf{p.process}, p.prior, p);
  expect_same(run(SrUkf{p.process}, prior, p), kf, 1e-9);
  // α = 0.5 at n = 4 gives Wc₀ = −0.25 < 0: the predict takes the Cholesky downdate branch.
  const MerweScaledSigmaPoints negative_center{.alpha = 0.5};
  ASSERT_LT(negative_center.weights(N).wc0, 0.0);
  expect_same(run(SrUkf{p.process, negative_center}, prior, p), kf, 1e-9);
}

// The iterated EKF is Gauss–Newton on the MAP cost
//   J(x) = ½ (x − x̄)ᵀ P⁻¹ (x − x̄) + ½ (z − h(x))ᵀ R⁻¹ (z − h(x))   (Bell & Cathey 1993),
// so at its fixed point the gradient P⁻¹(x − x̄) − Hᵀ R⁻¹ (z − h(x)) vanishes; one EKF step
// leaves a clearly non-zero gradient when h is strongly nonlinear over the prior.
TEST(Equivalence, IteratedEkfReachesTheMapEstimate) {
  const RangeBearing h;
  const Mat<2, 2> R = Vec<2>(0.01, 1e-6).asDiagonal();  // precise: nonlinearity dominates
  const Gaussian<Vec<4>> prior{Vec<4>(10.0, 0.0, 0.0, 0.0), Vec<4>(9.0, 9.0, 1.0, 1.0).asDiagonal()};
  const Vec<2> z(9.0, 0.6);  // ~35° off the prior bearing
  const auto gradient = [&](const Vec<4>& x) {
    Mat<2, 4> H;
    const Vec<2> zx = measure_with_jacobian(h, x, H);
    return Vec<4>(prior.cov.llt().solve(Vec<4>(x - prior.mean)) -
                  H.transpose() * R.llt().solve(RangeBearing::residual(z, zx)));
  };
  auto ekf_belief = prior, iekf_belief = prior;
  const ConstantVelocity<2> cv;
  ASSERT_EQ(Ekf{cv}.update(ekf_belief, h, z, R).status, Status::Accepted);
  const auto report = Ekf{cv, EkfOptions{.iterations = 50}}.update(iekf_belief, h, z, R);
  ASSERT_EQ(report.status, Status::Accepted);
  EXPECT_GT(report.iterations, 2);
  EXPECT_LT(report.iterations, 50);  // converged: stopped on the 1e-10 step
  const double scale = gradient(prior.mean + Vec<4>(1, 0, 0, 0)).norm();
  EXPECT_GT(gradient(ekf_belief.mean).norm(), 1e-2 * scale);
  EXPECT_LT(gradient(iekf_belief.mean).norm(), 1e-6 * scale);
}

TEST(Equivalence, SrUkfEqualsUkfOnNonlinearRangeBearing) {
  const ConstantVelocity<2> cv{.q = 0.1};
  const RangeBearing h{.sensor_position = Vec<2>(-50.0, 20.0)};
  const Mat<2, 2> R = Vec<2>(0.5 * 0.5, 0.01 * 0.01).asDiagonal();
  Gaussian<Vec<4>> full{Vec<4>(100.0, 50.0, -3.0, 2.0), Vec<4>(25, 25, 1, 1).asDiagonal()};
  SqrtGaussian<Vec<4>> sqrt_belief{full.mean, full.cov.llt().matrixL()};
  const Ukf ukf{cv};
  const SrUkf srukf{cv};
  std::mt19937_64 g(3);
  Vec<4> x = full.mean;
  for (int k = 0; k < 200; ++k) {
    x = test::sample<4>(cv(x, 0.5), cv.Q(0.5), g);
    const Vec<2> z = test::sample<2>(h(x), R, g);
    ASSERT_EQ(ukf.predict(full, 0.5), Status::Accepted);
    ASSERT_EQ(srukf.predict(sqrt_belief, 0.5), Status::Accepted);
    ASSERT_EQ(ukf.update(full, h, z, R).status, Status::Accepted);
    ASSERT_EQ(srukf.update(sqrt_belief, h, z, R).status, Status::Accepted);
    ASSERT_LT(test::max_abs_diff(full.mean, sqrt_belief.mean), 1e-9) << k;
    ASSERT_LT(test::max_abs_diff(full.cov, sqrt_belief.covariance()), 1e-9) << k;
  }
}

// A GNSS-like receiver: position only, or position and velocity, from one filter.
struct PositionVelocity {
  static constexpr int kDim = 4;
  Mat<4, 4> H() const { return Mat<4, 4>::Identity(); }
  template <class T>
  VecT<T, 4> operator()(const VecT<T, 4>& x) const {
    return x;
  }
};

TEST(Equivalence, MeasurementSizeMayChangeBetweenCalls) {
  const Kf kf{ConstantVelocity<2>{.q = 0.2}};
  Gaussian<Vec<4>> fixed{Vec<4>::Zero(), Mat<4, 4>::Identity()};
  Gaussian<Vec<4>> dynamic = fixed;
  const Mat<4, 4> R4 = 0.1 * Mat<4, 4>::Identity();
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(kf.predict(fixed, 0.1), Status::Accepted);
    ASSERT_EQ(kf.predict(dynamic, 0.1), Status::Accepted);
    const Vec<4> z(0.1 * k, 0.2, 1.0, 0.0);
    const bool with_velocity = k % 3 == 0;
    // Fixed-size models of two sizes...
    if (with_velocity)
      ASSERT_EQ(kf.update(fixed, PositionVelocity{}, z, R4).status, Status::Accepted);
    else
      ASSERT_EQ(
          kf.update(fixed, PositionMeasurement<2>{}, Vec<2>(z.head<2>()), Mat<2, 2>(R4.topLeftCorner<2, 2>()))
              .status,
          Status::Accepted);
    // ...equal one Dynamic-size model whose number of rows changes per call.
    const int m = with_velocity ? 4 : 2;
    const LinearObservation<Dynamic, 4> h{MatX(Mat<4, 4>::Identity()).topRows(m)};
    const auto r = kf.update(dynamic, h, VecX(z.head(m)), MatX(R4.topLeftCorner(m, m)));
    ASSERT_EQ(r.status, Status::Accepted);
    ASSERT_EQ(r.innovation.size(), m);
    ASSERT_LT(test::max_abs_diff(fixed.mean, dynamic.mean), 1e-14);
    ASSERT_LT(test::max_abs_diff(fixed.cov, dynamic.cov), 1e-14);
  }
}

TEST(Equivalence, MomentCorrectionEqualsJosephForm) {
  // The library's P − KCᵀ − CKᵀ + KSKᵀ with C = PHᵀ equals the Joseph form
  // (I − KH)P(I − KH)ᵀ + KRKᵀ for ANY gain K.
  const Mat<4, 4> P = test::random_spd<4>();
  const Mat<2, 4> H = test::randn_mat<2, 4>();
  const Mat<2, 2> R = test::random_spd<2>();
  const Mat<4, 2> K = test::randn_mat<4, 2>();  // deliberately not the optimal gain
  const Mat<4, 2> C = P * H.transpose();
  const Mat<2, 2> S = H * P * H.transpose() + R;
  const Mat<4, 4> I = Mat<4, 4>::Identity();
  const Mat<4, 4> joseph = (I - K * H) * P * (I - K * H).transpose() + K * R * K.transpose();
  Mat<4, 4> corrected = P;
  ASSERT_TRUE((correct_covariance_joseph<4, 2>(corrected, K, S, C)));
  EXPECT_LT(test::max_abs_diff(joseph, corrected), 1e-12);
}

// For the Kalman gain, the in-place P − Wᵀ W with W = D^-½ L⁻¹ Cᵀ (S = L D Lᵀ) is the Joseph
// form, exactly symmetric, for one row (W = cᵀ/√s, the rank-one P − u uᵀ) and for several.
template <int M>
void expect_whitened_correction_is_joseph() {
  const Mat<4, 4> P = test::random_spd<4>();
  const Mat<M, 4> H = test::randn_mat<M, 4>();
  const Mat<M, M> R = test::random_spd<M>();
  const Mat<4, M> C = P * H.transpose();
  const Mat<M, M> S = H * C + R;
  const Mat<4, M> K = C * S.inverse();
  const Mat<4, 4> I = Mat<4, 4>::Identity();
  const Mat<4, 4> joseph = (I - K * H) * P * (I - K * H).transpose() + K * R * K.transpose();
  const auto whitened = [&](const Mat<M, M>& S_used) {
    LdltFactor<M> f;
    EXPECT_TRUE(ldlt_factor(S_used, f));
    Mat<M, 4> W = C.transpose();
    whiten(f, W);
    return W;
  };
  Mat<4, 4> corrected = P;
  ASSERT_TRUE((correct_covariance_whitened<4, M>(corrected, whitened(S))));
  // 1e-12: P's entries are O(1) and the two forms differ by rounding in O(10) operations.
  EXPECT_LT(test::max_abs_diff(joseph, corrected), 1e-12);
  EXPECT_EQ(corrected, corrected.transpose());
  // A correction that would make a variance negative is refused and P left as it was.
  Mat<4, 4> refused = P;
  EXPECT_FALSE((correct_covariance_whitened<4, M>(refused, whitened(Mat<M, M>(1e-6 * S)))));
  EXPECT_EQ(refused, P);
}

TEST(Equivalence, KalmanGainTakesTheWhitenedJosephForm) {
  expect_whitened_correction_is_joseph<1>();
  expect_whitened_correction_is_joseph<2>();
  expect_whitened_correction_is_joseph<3>();
}

// Schmidt's consider update (Simon 2006, sec. 7.4) on x = (a, c) with c considered: the gain
// of a is the Kalman gain's row, c's mean and variance do not move, and P⁺ is the Joseph form
// of the projected gain (the true covariance of that estimate).
TEST(Equivalence, ConsiderStatesKeepTheirMeanAndVariance) {
  const Kf kf{ConstantVelocity<1>{}};
  const Mat<1, 2> H{{1.0, 0.5}};
  const LinearObservation<1, 2> h{H};
  Mat<2, 2> P;
  P << 2.0, 0.3, 0.3, 1.0;
  const Vec<2> x0(1.0, -1.0);
  const Mat<1, 1> R{0.5};
  const Vec<1> z{2.0};
  Gaussian<Vec<2>> b{x0, P};
  Consider policy{Standard{}, KeepStates<2>{Eigen::Array<bool, 2, 1>(true, false)}};
  ASSERT_EQ(kf.update(b, h, z, R, policy).status, Status::Accepted);
  const double S = (H * P * H.transpose())(0, 0) + R(0, 0);
  const Vec<2> K((P * H.transpose())(0, 0) / S, 0.0);
  const Mat<2, 2> A = Mat<2, 2>::Identity() - K * H;
  const Mat<2, 2> joseph = A * P * A.transpose() + K * R * K.transpose();
  EXPECT_NEAR(b.mean(0), x0(0) + K(0) * (z(0) - (H * x0)(0)), 1e-14);
  EXPECT_EQ(b.mean(1), x0(1));
  EXPECT_EQ(b.cov(1, 1), P(1, 1));
  EXPECT_LT(test::max_abs_diff(b.cov, joseph), 1e-14);
}

}  // namespace test_filter_equivalence
}  // namespace uavkf
