// Guaranteed-cost KF (filters/guaranteed_cost_kf.hpp). Without uncertainty it is the KF. With
// it, its bound P holds over Monte Carlo ensembles for admissible uncertainties (the constant
// extremes, random ones, and ones that depend on the state), where the nominal KF's own P is
// exceeded. P stays symmetric PSD over a long run, and bad input leaves the belief
// bit-identical.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "test_support.hpp"
#include "uavkf/filters/guaranteed_cost_kf.hpp"
#include "uavkf/filters/kf.hpp"
#include "uavkf/models/linear.hpp"

namespace uavkf {
namespace test_guaranteed_cost_kf {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <class Mx>
bool same_bits(const Mx& a, const Mx& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
template <int N>
bool same_bits(const GuaranteedCostBelief<N>& a, const GuaranteedCostBelief<N>& b) {
  return same_bits(a.mean, b.mean) && same_bits(a.error_bound, b.error_bound) &&
         same_bits(a.state_bound, b.state_bound);
}

// ---------------------------------------------------------------------------------------------
// 1. No uncertainty: the Kalman filter.

TEST(GuaranteedCostKf, WithoutUncertaintyItIsTheKalmanFilter) {
  // Two ways to switch it off: H1 = H2 = 0 (with E ≠ 0), or E = 0 so that τ = 0 (with H ≠ 0).
  for (const bool zero_e : {false, true}) {
    UncertainLinearSystem<3, 2, 2> s;
    s.A = 0.5 * test::randn_mat<3, 3>();
    s.C = test::randn_mat<2, 3>();
    s.Q = test::random_spd<3>(3, 0.2);
    s.R = test::random_spd<2>(2, 0.5);
    s.H1 = zero_e ? test::randn_mat<3, 2>() : Mat<3, 2>::Zero();
    s.H2 = zero_e ? test::randn_mat<2, 2>() : Mat<2, 2>::Zero();
    s.E = zero_e ? Mat<2, 3>::Zero() : test::randn_mat<2, 3>();
    const GuaranteedCostKf<3, 2, 2> gc(s);
    const Kf kf{LinearProcess<3>{s.A, s.Q}};
    const LinearObservation<2, 3> h{s.C};

    const Vec<3> x0 = test::randn<3>();
    const Mat<3, 3> P0 = test::random_spd<3>();
    auto b = GuaranteedCostBelief<3>::from_prior(x0, P0);
    Gaussian<Vec<3>> ref{x0, P0};
    // The two compute the same quantities in a different order (Joseph form here, the expanded
    // correction in the KF), all of order 1: they agree to rounding, far inside 1e-12.
    for (int k = 0; k < 50; ++k) {
      const Vec<2> z = 2.0 * test::randn<2>();
      const auto r = gc.update(b, z);
      const auto r_ref = kf.update(ref, h, z, s.R);
      ASSERT_EQ(r.status, Status::Accepted);
      ASSERT_EQ(r_ref.status, Status::Accepted);
      EXPECT_LT(test::max_abs_diff(r.innovation, r_ref.innovation), 1e-12) << k;
      EXPECT_LT(test::max_abs_diff(r.S, r_ref.S), 1e-12) << k;
      EXPECT_NEAR(r.nis, r_ref.nis, 1e-12) << k;
      EXPECT_LT(test::max_abs_diff(b.mean, ref.mean), 1e-12) << k;
      EXPECT_LT(test::max_abs_diff(b.covariance(), ref.cov), 1e-12) << k;
      ASSERT_EQ(gc.predict(b), Status::Accepted);
      ASSERT_EQ(kf.predict(ref, 1.0), Status::Accepted);
      EXPECT_LT(test::max_abs_diff(b.mean, ref.mean), 1e-12) << k;
      EXPECT_LT(test::max_abs_diff(b.covariance(), ref.cov), 1e-12) << k;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 2. The guarantee, over Monte Carlo ensembles.
//
// For each admissible uncertainty F, kRuns trajectories start from the same prior. At every
// step, after the update and after the prediction, the ensemble second moment Ê[e eᵀ] must not
// exceed the filter's P beyond Monte Carlo error: λmax(Ê[e eᵀ] − P) ≤ kSigmas · SE, with SE the
// standard error of the ensemble mean of (vᵀe)² along the eigenvector v where λmax is attained
// (its sample standard deviation over √kRuns). SE is estimated from the runs themselves, so no
// Gaussian assumption is needed (a state-dependent F makes e non-Gaussian). 5σ over
// 2 directions × 120 checks keeps the chance of a false alarm below 1e-4 even if they were
// independent (one-sided tail 2.9e-7 each); the seeds are fixed, so the outcome is too.
// The innovation is checked the same way against the report's S.

constexpr int kRuns = 2000;
constexpr int kSteps = 60;
constexpr int kSteadyFrom = 40;  // the bound and both filters have converged by then
constexpr double kSigmas = 5.0;

// λmax(Ê[e eᵀ] − B) and its standard error (above).
struct Excess {
  double lambda = 0.0;
  double se = 0.0;
  double margin() const { return lambda - kSigmas * se; }  // ≤ 0: consistent with B
  double sigmas() const { return lambda / se; }
};

template <int D>
Mat<D, D> second_moment(const std::vector<Vec<D>>& e) {
  Mat<D, D> S = Mat<D, D>::Zero();
  for (const auto& ei : e) S += ei * ei.transpose();
  return S / static_cast<double>(e.size());
}

template <int D>
Excess excess_over(const std::vector<Vec<D>>& e, const Mat<D, D>& B) {
  const Mat<D, D> diff = second_moment(e) - B;
  Excess x;
  Vec<D> v = Vec<D>::Ones();
  if constexpr (D == 1) {
    x.lambda = diff(0, 0);
  } else {
    Eigen::SelfAdjointEigenSolver<Mat<D, D>> es;
    es.computeDirect(diff);  // closed form for 2×2; eigenvalues ascending
    x.lambda = es.eigenvalues()(D - 1);
    v = es.eigenvectors().col(D - 1);
  }
  double mean = 0.0, sq = 0.0;
  for (const auto& ei : e) {
    const double s = v.dot(ei) * v.dot(ei);
    mean += s;
    sq += s * s;
  }
  const double n = static_cast<double>(e.size());
  mean /= n;
  x.se = std::sqrt((sq / n - mean * mean) / (n - 1.0));
  return x;
}

template <int M, int P>
struct Scenario {
  UncertainLinearSystem<2, M, P> system;
  Vec<2> x0;
  Mat<2, 2> P0;
};

// F_k, given the true state x_k: constant, or chosen adversarially from x_k. The same F_k acts
// on the measurement z_k and on the transition to x_k+1, as [ΔA_k; ΔC_k] = [H1; H2] F_k E.
template <int P>
using Uncertainty = std::function<Mat<P, P>(const Vec<2>&)>;

struct Summary {
  double worst_margin = -kInf;             // max over steps of Excess::margin() for P (≤ 0: holds)
  double worst_sigmas = -kInf;             // max over steps of λmax(Ê[e eᵀ] − P) / SE
  double worst_innovation_margin = -kInf;  // Excess::margin() of Ê[ν νᵀ] against the report's S
  double trace_ratio = 0.0;                // steady state tr Ê[e eᵀ] / tr P (after the update)
  double kf_trace_ratio = 0.0;             // steady state tr Ê[e eᵀ] / tr P of the nominal KF
  double kf_worst_sigmas = -kInf;          // steady state max of λmax(Ê[e eᵀ] − P_kf) / SE
};

// The update is x̂ ← x̂ + K (z − C x̂) with K independent of the data (like a KF gain), so all
// runs share it: read it off a filter once per step, as the posterior mean of a zero-mean copy
// of the belief given unit measurements, instead of recomputing the same bound in every run.
template <int M, class Update>
Mat<2, M> gain_of(Update&& update_from_zero) {
  Mat<2, M> K;
  for (int j = 0; j < M; ++j) K.col(j) = update_from_zero(Vec<M>(Vec<M>::Unit(j)));
  return K;
}

template <int M, int P>
Summary monte_carlo(const Scenario<M, P>& sc, const Uncertainty<P>& F, std::uint64_t seed) {
  const auto& s = sc.system;
  const GuaranteedCostKf<2, M, P> gc(s);
  const Kf kf{LinearProcess<2>{s.A, s.Q}};  // designed on the nominal A, C
  const LinearObservation<M, 2> h{s.C};
  auto b = GuaranteedCostBelief<2>::from_prior(sc.x0, sc.P0);
  Gaussian<Vec<2>> b_kf{sc.x0, sc.P0};

  std::mt19937_64 g(seed);
  std::vector<Vec<2>> x(kRuns), xg(kRuns, sc.x0), xk(kRuns, sc.x0), eg(kRuns), ek(kRuns);
  std::vector<Vec<M>> nu(kRuns);
  for (auto& xi : x) xi = test::sample<2>(sc.x0, sc.P0, g);
  const Vec<M> zero_m = Vec<M>::Zero();
  const Mat<M, M> L_R = s.R.llt().matrixL();  // noise = L n, n ~ N(0, I), factored once
  const Mat<2, 2> L_Q = s.Q.llt().matrixL();

  Summary out;
  auto check_bound = [&] {
    const Excess ex = excess_over(eg, b.error_bound);
    out.worst_margin = std::max(out.worst_margin, ex.margin());
    out.worst_sigmas = std::max(out.worst_sigmas, ex.sigmas());
  };
  for (int k = 0; k < kSteps; ++k) {
    const Mat<2, M> K = gain_of<M>([&](const Vec<M>& z) {
      auto c = b;
      c.mean.setZero();
      EXPECT_EQ(gc.update(c, z).status, Status::Accepted);
      return c.mean;
    });
    const Mat<2, M> K_kf = gain_of<M>([&](const Vec<M>& z) {
      auto c = b_kf;
      c.mean.setZero();
      EXPECT_EQ(kf.update(c, h, z, s.R).status, Status::Accepted);
      return c.mean;
    });
    const auto report = gc.update(b, zero_m);  // advances the bound; its mean is not used
    EXPECT_EQ(report.status, Status::Accepted);
    EXPECT_EQ(kf.update(b_kf, h, zero_m, s.R).status, Status::Accepted);

    for (int r = 0; r < kRuns; ++r) {
      const Mat<P, P> Fr = F(x[r]);
      const Vec<M> z = (s.C + s.H2 * Fr * s.E) * x[r] + L_R * test::randn<M>(M, g);
      nu[r] = z - s.C * xg[r];
      xg[r] += K * nu[r];
      xk[r] += K_kf * (z - s.C * xk[r]);
      eg[r] = x[r] - xg[r];
      ek[r] = x[r] - xk[r];
    }
    check_bound();
    out.worst_innovation_margin = std::max(out.worst_innovation_margin, excess_over(nu, report.S).margin());
    if (k >= kSteadyFrom) {
      constexpr double kSteady = kSteps - kSteadyFrom;
      out.trace_ratio += second_moment(eg).trace() / b.error_bound.trace() / kSteady;
      out.kf_trace_ratio += second_moment(ek).trace() / b_kf.cov.trace() / kSteady;
      out.kf_worst_sigmas = std::max(out.kf_worst_sigmas, excess_over(ek, b_kf.cov).sigmas());
    }

    for (int r = 0; r < kRuns; ++r) {
      const Mat<P, P> Fr = F(x[r]);
      x[r] = (s.A + s.H1 * Fr * s.E) * x[r] + L_Q * test::randn<2>(2, g);
      xg[r] = s.A * xg[r];
      xk[r] = s.A * xk[r];
      eg[r] = x[r] - xg[r];
    }
    EXPECT_EQ(gc.predict(b), Status::Accepted);
    EXPECT_EQ(kf.predict(b_kf, 1.0), Status::Accepted);
    check_bound();
  }
  return out;
}

// A stable 2-state system, [[0.9, 0.1], [0, 0.8]] nominally, whose second pole lies anywhere in
// [0.7, 0.9], measured through the first state with a gain error on the second:
// ΔA = [0; 0.1] F [0 1], ΔC = 0.2 F [0 1], F ∈ [−1, 1].
Scenario<1, 1> scalar_scenario() {
  Scenario<1, 1> sc;
  auto& s = sc.system;
  s.A << 0.9, 0.1, 0.0, 0.8;
  s.C << 1.0, 0.0;
  s.Q = 0.1 * Mat<2, 2>::Identity();
  s.R << 0.1;
  s.H1 << 0.0, 0.1;
  s.H2 << 0.2;
  s.E << 0.0, 1.0;
  sc.x0 << 1.0, 0.5;
  sc.P0 = Mat<2, 2>::Identity();
  return sc;
}

// Two uncertainty channels and a 2-D measurement, E = I: ΔA = diag(0.03, 0.05) F,
// ΔC = 0.1 F, ‖F‖ ≤ 1.
Scenario<2, 2> vector_scenario() {
  Scenario<2, 2> sc;
  auto& s = sc.system;
  s.A << 0.9, 0.1, 0.0, 0.8;
  s.C << 1.0, 0.0, 0.5, 1.0;
  s.Q = 0.1 * Mat<2, 2>::Identity();
  s.R << 0.1, 0.0, 0.0, 0.2;
  s.H1 << 0.03, 0.0, 0.0, 0.05;
  s.H2 = 0.1 * Mat<2, 2>::Identity();
  s.E = Mat<2, 2>::Identity();
  sc.x0 << 1.0, 0.5;
  sc.P0 = Mat<2, 2>::Identity();
  return sc;
}

// A random F with spectral norm `norm`.
Mat<2, 2> random_contraction(double norm, std::mt19937_64& g) {
  std::normal_distribution<double> n;
  const Mat<2, 2> F{{n(g), n(g)}, {n(g), n(g)}};
  Eigen::SelfAdjointEigenSolver<Mat<2, 2>> es;
  es.computeDirect(F.transpose() * F);
  return norm / std::sqrt(es.eigenvalues()(1)) * F;
}

void print(const char* name, const Summary& s) {
  std::printf(
      "%-22s tr ensemble/bound %.3f (closest %+.1f SE)   nominal KF: tr ensemble/P %.3f "
      "(worst %+.1f SE)\n",
      name, s.trace_ratio, s.worst_sigmas, s.kf_trace_ratio, s.kf_worst_sigmas);
}

TEST(GuaranteedCostKf, BoundHoldsForEveryAdmissibleScalarUncertainty) {
  const Scenario<1, 1> sc = scalar_scenario();
  std::mt19937_64 g(11);  // its own generator: the draws do not depend on which tests run
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const double f1 = uniform(g), f2 = uniform(g);
  auto constant = [](double f) -> Uncertainty<1> { return [f](const Vec<2>&) { return Mat<1, 1>(f); }; };
  struct Case {
    const char* name;
    Uncertainty<1> F;
  };
  const Case cases[] = {
      {"F = +1", constant(1.0)},
      {"F = -1", constant(-1.0)},
      {"F = u1 (uniform)", constant(f1)},
      {"F = u2 (uniform)", constant(f2)},
      // ΔA x = 0.1 |x2| on the second state, always pushing the same way: an F chosen from the
      // state, admissible here as the derivation never takes F independent of x.
      {"F_k = sign(x2)", [](const Vec<2>& x) { return Mat<1, 1>(x(1) >= 0.0 ? 1.0 : -1.0); }},
  };
  std::vector<Summary> results;
  std::uint64_t seed = 1;
  for (const Case& c : cases) {
    results.push_back(monte_carlo<1, 1>(sc, c.F, seed++));
    const Summary& s = results.back();
    print(c.name, s);
    EXPECT_LE(s.worst_margin, 0.0) << c.name;
    EXPECT_LE(s.worst_innovation_margin, 0.0) << c.name;
  }
  // How conservative the bound is, tr Ê[e eᵀ] / tr P at steady state: measured 0.56 for F = +1
  // (the tightest case) and 0.36 to 0.51 for the others. Below 0.3 for F = +1 would mean the
  // bound lost its tightness.
  EXPECT_GT(results[0].trace_ratio, 0.3);
  // The nominal KF under F = +1: measured 1.57 times its own P, and λmax(Ê − P_kf) 15.6 SE above
  // zero, so the ensemble check above does catch a bound that is exceeded.
  EXPECT_GT(results[0].kf_trace_ratio, 1.2);
  EXPECT_GT(results[0].kf_worst_sigmas, kSigmas);
}

TEST(GuaranteedCostKf, BoundHoldsForEveryAdmissibleMatrixUncertainty) {
  const Scenario<2, 2> sc = vector_scenario();
  std::mt19937_64 g(12);
  auto constant = [](const Mat<2, 2>& F) -> Uncertainty<2> { return [F](const Vec<2>&) { return F; }; };
  struct Case {
    const char* name;
    Uncertainty<2> F;
  };
  const Case cases[] = {
      {"F = I", constant(Mat<2, 2>::Identity())},
      {"F = -I", constant(-Mat<2, 2>::Identity())},
      {"F random, |F| = 1", constant(random_contraction(1.0, g))},
      {"F random, |F| = 0.5", constant(random_contraction(0.5, g))},
      // F u = ‖u‖ (0, 1)ᵀ for u = E x = x: a rank-one F chosen from the state that attains
      // (F u)(F u)ᵀ ≤ ‖u‖² I, the step of the derivation that is loose for P > 1, along the
      // larger H1 column.
      {"F_k = (0 1)' x' / |x|",
       [](const Vec<2>& x) {
         const double n = x.norm();
         return n > 0.0 ? Mat<2, 2>(Vec<2>(0.0, 1.0) * x.transpose() / n) : Mat<2, 2>::Zero();
       }},
  };
  std::uint64_t seed = 100;
  for (const Case& c : cases) {
    const Summary s = monte_carlo<2, 2>(sc, c.F, seed++);
    print(c.name, s);
    EXPECT_LE(s.worst_margin, 0.0) << c.name;
    EXPECT_LE(s.worst_innovation_margin, 0.0) << c.name;
  }
}

double lambda_max(const Mat<2, 2>& S) {
  Eigen::SelfAdjointEigenSolver<Mat<2, 2>> es;
  es.computeDirect(S);
  return es.eigenvalues()(1);
}

// For a constant F the second moment Z = E[ζ ζᵀ] of ζ = [x; e] propagates in closed form, given
// the filter's gains (read off as above):
//   update   ζ⁺ = [[I, 0], [−K ΔC, I − K C]] ζ − [0; K v],
//   predict  ζ⁺ = [[A + ΔA, 0], [ΔA, A]] ζ + [w; w].
// Returns the largest λmax(Z_ee − P) / λmax(P) and λmax(Z_xx − X) / λmax(X) over 200 steps.

template <int M, int P>
std::pair<double, double> exact_excess(const Scenario<M, P>& sc, const Mat<P, P>& F) {
  const auto& s = sc.system;
  const GuaranteedCostKf<2, M, P> gc(s);
  const Mat<2, 2> dA = s.H1 * F * s.E;
  const Mat<M, 2> dC = s.H2 * F * s.E;
  auto b = GuaranteedCostBelief<2>::from_prior(sc.x0, sc.P0);
  Mat<4, 4> Z;
  Z << sc.P0 + sc.x0 * sc.x0.transpose(), sc.P0, sc.P0, sc.P0;
  std::pair<double, double> worst{-kInf, -kInf};
  auto check = [&] {
    worst.first = std::max(worst.first, lambda_max(Mat<2, 2>(Z.bottomRightCorner<2, 2>()) - b.error_bound) /
                                            lambda_max(b.error_bound));
    worst.second = std::max(worst.second, lambda_max(Mat<2, 2>(Z.topLeftCorner<2, 2>()) - b.state_bound) /
                                              lambda_max(b.state_bound));
  };
  for (int k = 0; k < 200; ++k) {
    const Mat<2, M> K = gain_of<M>([&](const Vec<M>& z) {
      auto c = b;
      c.mean.setZero();
      EXPECT_EQ(gc.update(c, z).status, Status::Accepted);
      return c.mean;
    });
    EXPECT_EQ(gc.update(b, Vec<M>::Zero()).status, Status::Accepted);
    Mat<4, 4> T = Mat<4, 4>::Identity();
    T.bottomLeftCorner<2, 2>() = -K * dC;
    T.bottomRightCorner<2, 2>() -= K * s.C;
    Z = T * Z * T.transpose();
    Z.bottomRightCorner<2, 2>() += K * s.R * K.transpose();
    check();

    T << s.A + dA, Mat<2, 2>::Zero(), dA, s.A;
    Mat<4, 4> W;
    W << s.Q, s.Q, s.Q, s.Q;
    Z = T * Z * T.transpose() + W;
    EXPECT_EQ(gc.predict(b), Status::Accepted);
    check();
  }
  return worst;
}

// The guarantee without Monte Carlo error, for constant F: the exact Z_ee stays below P and
// Z_xx below X at every step, to 1e-12 relative for rounding. Measured closest approach of
// Z_ee to P: 2% of λmax(P) for F = ±1, 3% to 13% for the other F; X equals Z_xx until the
// first prediction (excess 0), and stays above it after.
TEST(GuaranteedCostKf, ExactSecondMomentStaysBelowTheBound) {
  std::mt19937_64 g(13);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (const double f : {1.0, -1.0, 0.0, uniform(g)}) {
    const auto [e, x] = exact_excess<1, 1>(scalar_scenario(), Mat<1, 1>(f));
    std::printf("scalar F = %+.3f: max lmax(Z_ee - P)/lmax(P) %+.4f, state %+.1e\n", f, e, x);
    EXPECT_LE(e, 1e-12) << f;
    EXPECT_LE(x, 1e-12) << f;
  }
  for (const Mat<2, 2>& F :
       {Mat<2, 2>(Mat<2, 2>::Identity()), Mat<2, 2>(-Mat<2, 2>::Identity()), random_contraction(1.0, g)}) {
    const auto [e, x] = exact_excess<2, 2>(vector_scenario(), F);
    std::printf("matrix F: max lmax(Z_ee - P)/lmax(P) %+.4f, state %+.1e\n", e, x);
    EXPECT_LE(e, 1e-12) << F;
    EXPECT_LE(x, 1e-12) << F;
  }
}

// ---------------------------------------------------------------------------------------------
// 3. Invariants and bad input.

TEST(GuaranteedCostKf, BoundsStaySymmetricPsdOverALongRun) {
  const Scenario<2, 2> sc = vector_scenario();
  const GuaranteedCostKf<2, 2, 2> gc(sc.system);
  const auto& s = sc.system;
  auto b = GuaranteedCostBelief<2>::from_prior(sc.x0, sc.P0);
  std::mt19937_64 g(3);
  Vec<2> x = test::sample<2>(sc.x0, sc.P0, g);
  for (int k = 0; k < 500; ++k) {
    const Mat<2, 2> F = random_contraction(1.0, g);  // a new admissible F at every step
    const Vec<2> z = (s.C + s.H2 * F * s.E) * x + test::sample<2>(Vec<2>::Zero(), s.R, g);
    ASSERT_EQ(gc.update(b, z).status, Status::Accepted) << k;
    ASSERT_TRUE(test::IsSymmetricPsd(b.error_bound)) << "step " << k;
    x = (s.A + s.H1 * F * s.E) * x + test::sample<2>(Vec<2>::Zero(), s.Q, g);
    ASSERT_EQ(gc.predict(b), Status::Accepted) << k;
    ASSERT_TRUE(test::IsSymmetricPsd(b.error_bound)) << "step " << k;
    ASSERT_TRUE(test::IsSymmetricPsd(b.state_bound)) << "step " << k;
  }
}

class GuaranteedCostBadInput : public ::testing::Test {
 protected:
  const Scenario<2, 2> sc = vector_scenario();
  GuaranteedCostBelief<2> belief = GuaranteedCostBelief<2>::from_prior(sc.x0, sc.P0);

  void SetUp() override {
    const GuaranteedCostKf<2, 2, 2> gc(sc.system);
    for (int k = 0; k < 3; ++k) {  // a belief away from the prior
      ASSERT_EQ(gc.update(belief, Vec<2>(0.3, -0.2)).status, Status::Accepted);
      ASSERT_EQ(gc.predict(belief), Status::Accepted);
    }
  }
};

TEST_F(GuaranteedCostBadInput, NanOrInfMeasurementIsInvalidInput) {
  const GuaranteedCostKf<2, 2, 2> gc(sc.system);
  const auto before = belief;
  for (double bad : {kNaN, kInf, -kInf}) {
    for (int i = 0; i < 2; ++i) {
      Vec<2> z(0.1, 0.2);
      z(i) = bad;
      const auto report = gc.update(belief, z);
      EXPECT_EQ(report.status, Status::InvalidInput);
      EXPECT_EQ(report.weight, 0.0);
      EXPECT_TRUE(same_bits(belief, before));
    }
  }
}

TEST_F(GuaranteedCostBadInput, NonFiniteBeliefIsInvalidInputNotPropagated) {
  const GuaranteedCostKf<2, 2, 2> gc(sc.system);
  const auto corrupt_and_check = [&](auto corrupt) {
    auto b = belief;
    corrupt(b);
    const auto before = b;
    EXPECT_EQ(gc.predict(b), Status::InvalidInput);
    EXPECT_TRUE(same_bits(b, before));
    EXPECT_EQ(gc.update(b, Vec<2>(0.1, 0.2)).status, Status::InvalidInput);
    EXPECT_TRUE(same_bits(b, before));
  };
  corrupt_and_check([](auto& b) { b.mean(1) = kNaN; });
  corrupt_and_check([](auto& b) { b.error_bound(0, 1) = b.error_bound(1, 0) = kNaN; });
  corrupt_and_check([](auto& b) { b.state_bound(1, 1) = kInf; });
}

TEST_F(GuaranteedCostBadInput, NumericalFailureLeavesTheBeliefUntouched) {
  const auto before = belief;
  auto bad_r = sc.system;
  bad_r.R = -100.0 * Mat<2, 2>::Identity();  // S = … + R is not positive definite
  const GuaranteedCostKf<2, 2, 2> with_bad_r(bad_r);
  EXPECT_EQ(with_bad_r.update(belief, Vec<2>(0.1, 0.2)).status, Status::NumericalFailure);
  EXPECT_TRUE(same_bits(belief, before));
  auto overflow = sc.system;
  overflow.A = 1e200 * Mat<2, 2>::Identity();  // A P Aᵀ overflows to Inf
  const GuaranteedCostKf<2, 2, 2> overflowing(overflow);
  EXPECT_EQ(overflowing.predict(belief), Status::NumericalFailure);
  EXPECT_TRUE(same_bits(belief, before));
}

}  // namespace test_guaranteed_cost_kf
}  // namespace uavkf
