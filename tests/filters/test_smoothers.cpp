// The RTS smoother equals the batch solution of the whole linear-Gaussian problem, computed
// independently in information form: Λ x = η with Λ, η summed from the prior, every
// transition x_k+1 − F x_k ~ N(0, Q) and every measurement z_k − H x_k ~ N(0, R). The
// smoothed means are Λ⁻¹η and the covariances the diagonal blocks of Λ⁻¹ (Bierman 1977).
#include "test_support.hpp"
#include "uavkf/core.hpp"

namespace uavkf {
namespace test_smoothers {

constexpr int N = 4, M = 2, T = 30;
using Belief = Gaussian<Vec<N>>;

struct Problem {
  ConstantVelocity<2> model{.q = 0.4};
  double dt = 0.5;
  PositionMeasurement<2> h;
  Mat<M, M> R = Vec<2>(0.3, 0.5).asDiagonal();
  Belief prior{Vec<4>(0.0, 1.0, 1.0, -0.5), Vec<4>(4.0, 4.0, 1.0, 1.0).asDiagonal()};
  std::vector<Vec<M>> z;
  Problem() {
    std::mt19937_64 g(5);
    Vec<N> x = test::sample<N>(prior.mean, prior.cov, g);
    for (int k = 0; k < T; ++k) {
      if (k > 0) x = test::sample<N>(model(x, dt), model.Q(dt), g);
      z.push_back(test::sample<M>(h(x), R, g));
    }
  }
};

std::vector<Belief> batch_solution(const Problem& p) {
  MatX Lambda = MatX::Zero(N * T, N * T);
  VecX eta = VecX::Zero(N * T);
  const Mat<N, N> P0i = p.prior.cov.inverse();  // test oracle only: small, well-conditioned
  Lambda.topLeftCorner<N, N>() += P0i;
  eta.head<N>() += P0i * p.prior.mean;
  const Mat<N, N> Qi = p.model.Q(p.dt).inverse();
  const Mat<N, N> F = p.model.F(p.dt);
  const Mat<M, N> H = p.h.H();
  const Mat<M, M> Ri = p.R.inverse();
  for (int k = 0; k < T; ++k) {
    Lambda.block<N, N>(N * k, N * k) += H.transpose() * Ri * H;
    eta.segment<N>(N * k) += H.transpose() * Ri * p.z[k];
    if (k + 1 < T) {
      Mat<N, 2 * N> A;
      A << -F, Mat<N, N>::Identity();
      Lambda.block<2 * N, 2 * N>(N * k, N * k) += A.transpose() * Qi * A;
    }
  }
  const MatX cov = Lambda.inverse();
  const VecX mean = Lambda.ldlt().solve(eta);
  std::vector<Belief> out;
  for (int k = 0; k < T; ++k) out.push_back({mean.segment<N>(N * k), cov.block<N, N>(N * k, N * k)});
  return out;
}

struct Pass {
  std::vector<Belief> filtered, smoothed;
};

template <class Filter>
Pass filter_and_smooth(const Filter& f, const Problem& p) {
  Pass out;
  Belief b = p.prior;
  EXPECT_EQ(f.update(b, p.h, p.z[0], p.R).status, Status::Accepted);
  RtsSmoother<Vec<N>> smoother;
  smoother.start(b);
  out.filtered.push_back(b);
  for (int k = 1; k < T; ++k) {
    Mat<N, N> C = Mat<N, N>::Zero();
    EXPECT_EQ(f.predict(b, p.dt, &C), Status::Accepted);
    const Belief predicted = b;
    EXPECT_EQ(f.update(b, p.h, p.z[k], p.R).status, Status::Accepted);
    smoother.add(predicted, C, b);
    out.filtered.push_back(b);
  }
  EXPECT_EQ(smoother.smooth(out.smoothed), Status::Accepted);
  return out;
}

void expect_same(const std::vector<Belief>& a, const std::vector<Belief>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_LT(test::max_abs_diff(a[k].mean, b[k].mean), tol) << "step " << k;
    EXPECT_LT(test::max_abs_diff(a[k].cov, b[k].cov), tol) << "step " << k;
  }
}

// Tolerance 1e-9: the batch oracle inverts a 120×120 information matrix (condition ~1e4).
TEST(RtsSmoother, KfSmootherEqualsBatchInformationSolution) {
  const Problem p;
  expect_same(filter_and_smooth(Kf{p.model}, p).smoothed, batch_solution(p), 1e-9);
}

TEST(RtsSmoother, EkfSmootherEqualsBatchOnLinearModel) {
  const Problem p;
  expect_same(filter_and_smooth(Ekf{p.model}, p).smoothed, batch_solution(p), 1e-9);
}

TEST(RtsSmoother, UnscentedSmootherEqualsBatchOnLinearModel) {
  const Problem p;
  expect_same(filter_and_smooth(Ukf{p.model}, p).smoothed, batch_solution(p), 1e-9);
}

TEST(RtsSmoother, SmoothingNeverIncreasesVariance) {
  const Problem p;
  const Pass pass = filter_and_smooth(Kf{p.model}, p);
  for (int k = 0; k < T; ++k)
    EXPECT_TRUE(test::IsSymmetricPsd(Mat<N, N>(pass.filtered[k].cov - pass.smoothed[k].cov))) << k;
}

TEST(RtsSmoother, EmptySmootherReportsInvalidInput) {
  std::vector<Belief> out;
  EXPECT_EQ(RtsSmoother<Vec<N>>{}.smooth(out), Status::InvalidInput);
}

}  // namespace test_smoothers
}  // namespace uavkf
