// The hand-written baseline: the Kalman filter an engineer tunes by hand for one problem,
// written directly in Eigen without the library, on the same matrices and measurements as
// KF/fixed/<size>. It is the form of ../shared/perf/hand_kf.hpp's KFTuned (the practical
// limit the project is measured against), so its times match that one's:
//   predict:  x = F x;  P = (F P) Fᵀ + Q
//   update:   C = P Hᵀ once;  S = H C + R;  K = C S⁻¹ (closed-form inverse for m <= 4, an
//             LLT solve above);  x += K (z − H x);  P −= K Cᵀ
// No input checks, no symmetrisation, no report: what the library's guarantees cost is the
// difference. Before timing, each benchmark checks that the baseline and uavkf::Kf agree on
// the problem, so both sides compute the same thing. The same code with Eigen::Dynamic
// matrices is the dynamic baseline.
#include <algorithm>
#include <string>
#include <vector>

#include "common.hpp"

namespace uavkf_bench {
namespace {

template <int N, int M>
struct HandwrittenKf {
  Mat<N, N> F, Q;
  Mat<M, N> H;
  Mat<M, M> R;

  void predict(Vec<N>& x, Mat<N, N>& P) const {
    x = F * x;
    const Mat<N, N> FP = F * P;
    P.noalias() = FP * F.transpose();
    P += Q;
  }

  bool update(Vec<N>& x, Mat<N, N>& P, const Vec<M>& z) const {
    Mat<N, M> PHt;
    PHt.noalias() = P * H.transpose();
    Mat<M, M> S;
    S.noalias() = H * PHt;
    S += R;
    Mat<N, M> K;
    if constexpr (M != uavkf::Dynamic && M <= 4) {
      // S read as symmetric (its lower triangle), as a Cholesky solve reads it: with the full,
      // slightly asymmetric S of a P −= K Cᵀ that is never symmetrised, the inverse's gain
      // feeds the asymmetry back and the n=6/m=3 problem drifts 5e-4 off the exact filter.
      const Mat<M, M> S_sym = S.template selfadjointView<Eigen::Lower>();
      K.noalias() = PHt * S_sym.inverse();
    } else {
      const Eigen::LLT<Mat<M, M>> llt(S);
      if (llt.info() != Eigen::Success) return false;
      K = llt.solve(PHt.transpose()).transpose();
    }
    const Vec<M> y = z - H * x;  // first: x must not be read while it is written
    x.noalias() += K * y;
    P.noalias() -= K * PHt.transpose();
    return true;
  }
};

/// Largest difference between a baseline with matrices of sizes NN, MM (fixed or Dynamic) and
/// uavkf::Kf over `steps` steps of the problem, relative to the size of the numbers.
template <int NN, int MM, int N, int M>
double disagreement(const LinearProblem<N, M>& p, int steps) {
  const HandwrittenKf<NN, MM> base{p.F, p.Q, p.H, p.R};
  const uavkf::Kf<uavkf::LinearProcess<N>> kf(uavkf::LinearProcess<N>{p.F, p.Q});
  const uavkf::LinearObservation<M, N> h{p.H};
  Vec<NN> x = p.x0;
  Mat<NN, NN> P = p.P0;
  uavkf::Gaussian<Vec<N>> b{p.x0, p.P0};
  double worst = 0.0;
  for (int k = 0; k < steps; ++k) {
    base.predict(x, P);
    if (!base.update(x, P, Vec<MM>(p.z[k % kRing]))) return 1e300;
    if (kf.predict(b, kDt) != uavkf::Status::Accepted) return 1e300;
    if (kf.update(b, h, p.z[k % kRing], p.R).status != uavkf::Status::Accepted) return 1e300;
    worst = std::max({worst, (x - b.mean).cwiseAbs().maxCoeff() / (1.0 + x.cwiseAbs().maxCoeff()),
                      (P - b.cov).cwiseAbs().maxCoeff() / P.cwiseAbs().maxCoeff()});
  }
  return worst;
}

/// The baseline on the problem of size N, M, with matrices of size NN, MM: N, M for the
/// fixed-size baseline, Dynamic for the dynamic one (a floor for KF/dynamic: what Eigen's heap
/// temporaries cost without any library around them).
template <int N, int M, int NN, int MM, Op op>
void baseline(benchmark::State& state) {
  const auto& p = linear_problem<N, M>();
  if (const double d = disagreement<NN, MM>(p, 300); !(d < 1e-9)) {
    state.SkipWithError(("baseline disagrees with uavkf::Kf by " + std::to_string(d)).c_str());
    return;
  }
  const HandwrittenKf<NN, MM> base{p.F, p.Q, p.H, p.R};
  const std::vector<Vec<MM>> zs(p.z.begin(), p.z.end());
  Vec<NN> x = p.x0;
  Mat<NN, NN> P = p.P0;
  long failures = 0;
  std::size_t i = 0;
  for (int k = 0; k < kWarmup; ++k, i = next(i)) {
    base.predict(x, P);
    failures += !base.update(x, P, zs[i]);
  }
  if (op == Op::Update) base.predict(x, P);
  const Vec<NN> x_start = x;
  const Mat<NN, NN> P_start = P;
  failures = 0;
  for (auto _ : state) {
    if constexpr (op == Op::Update) {
      if ((i & 63) == 0) x = x_start, P = P_start;  // as run_filter does for update-only
    }
    if constexpr (op != Op::Update) base.predict(x, P);
    if constexpr (op != Op::Predict) failures += !base.update(x, P, zs[i]);
    i = next(i);
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(P);
    benchmark::ClobberMemory();
  }
  finish(state, failures, uavkf::Gaussian<Vec<NN>>{x, P});
}

template <int N, int M>
void register_sizes() {
  const std::string tag = "n" + std::to_string(N) + "_m" + std::to_string(M);
  add("Baseline/handwritten_kf/" + tag, baseline<N, M, N, M, Op::Step>);
  add("Baseline/handwritten_kf_dynamic/" + tag, baseline<N, M, uavkf::Dynamic, uavkf::Dynamic, Op::Step>);
}

const bool registered = [] {
  register_sizes<4, 2>();
  register_sizes<6, 3>();
  register_sizes<15, 6>();
  add("Baseline/handwritten_kf/n6_m3/predict", baseline<6, 3, 6, 3, Op::Predict>);
  add("Baseline/handwritten_kf/n6_m3/update", baseline<6, 3, 6, 3, Op::Update>);
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
