#pragma once
// Shared set-up for the uavkf benchmarks. Every benchmark times one filter operation per
// iteration (so "Time" is ns/step, and items_per_second is steps per second) on a problem
// generated once from a fixed seed. Measurements are drawn beforehand into a ring of kRing
// vectors consistent with the model, so no random number is generated inside a timed loop, and
// the filter is run kWarmup steps before timing so it is in steady state.
#include <cmath>
#include <cstddef>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Eigenvalues>

#include "uavkf/core.hpp"

namespace uavkf_bench {

using uavkf::Mat;
using uavkf::Vec;

inline constexpr std::size_t kRing = 1024;  ///< measurements cycled through (a power of two)
inline constexpr int kWarmup = 256;         ///< untimed steps before timing
inline constexpr double kDt = 0.1;          ///< s per step

inline std::size_t next(std::size_t i) { return (i + 1) & (kRing - 1); }

template <int R, int C>
Mat<R, C> gaussian_matrix(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Mat<R, C> A;
  for (Eigen::Index i = 0; i < A.size(); ++i) A(i) = g(rng);
  return A;
}

template <int N>
Mat<N, N> random_pd(std::mt19937_64& rng, double scale) {
  const Mat<N, N> B = gaussian_matrix<N, N>(rng);
  return scale * (B * B.transpose() / N + Mat<N, N>::Identity());
}

template <int N>
Vec<N> sample(std::mt19937_64& rng, const Mat<N, N>& cov) {
  const Mat<N, N> L = cov.llt().matrixL();
  return L * gaussian_matrix<N, 1>(rng);
}

/// x' = F x + w, z = H x + v with a seeded random near-identity stable F (spectral radius
/// 0.98 at most), dense positive definite Q and R, and a dense H. The measurement ring follows
/// one simulated trajectory (the wrap from the last back to the first is a single ordinary
/// innovation jump; the linear filter's covariance does not depend on z at all).
template <int N, int M>
struct LinearProblem {
  Mat<N, N> F, Q, P0;
  Mat<M, N> H;
  Mat<M, M> R;
  Vec<N> x0;
  std::vector<Vec<M>> z;

  explicit LinearProblem(unsigned seed) {
    std::mt19937_64 rng(seed);
    F = 0.95 * Mat<N, N>::Identity() + (0.1 / std::sqrt(double(N))) * gaussian_matrix<N, N>(rng);
    const double rho = Eigen::EigenSolver<Mat<N, N>>(F, false).eigenvalues().cwiseAbs().maxCoeff();
    if (rho > 0.98) F *= 0.98 / rho;
    Q = random_pd<N>(rng, 0.01);
    R = random_pd<M>(rng, 0.1);
    H = gaussian_matrix<M, N>(rng);
    P0 = Mat<N, N>::Identity();
    Vec<N> x = sample<N>(rng, P0);
    for (int k = 0; k < 200; ++k) x = F * x + sample<N>(rng, Q);  // forget the start
    x0 = x;
    z.reserve(kRing);
    for (std::size_t k = 0; k < kRing; ++k) {
      x = F * x + sample<N>(rng, Q);
      z.push_back(H * x + sample<M>(rng, R));
    }
  }
};

/// One problem per size, shared by every benchmark of that size (fixed, dynamic, baseline).
template <int N, int M>
const LinearProblem<N, M>& linear_problem() {
  static const LinearProblem<N, M> p(1000u * N + M);
  return p;
}

/// The same problem as Eigen::Dynamic-size objects.
struct DynamicProblem {
  uavkf::MatX F, Q, P0, H, R;
  uavkf::VecX x0;
  std::vector<uavkf::VecX> z;
  template <int N, int M>
  explicit DynamicProblem(const LinearProblem<N, M>& p)
      : F(p.F), Q(p.Q), P0(p.P0), H(p.H), R(p.R), x0(p.x0), z(p.z.begin(), p.z.end()) {}
};

template <class Belief>
const auto& covariance_of(const Belief& b) {
  if constexpr (requires { b.sqrt_cov; }) {
    return b.sqrt_cov;
  } else {
    return b.cov;
  }
}

/// A refusal (bad input, numerical failure); a gate's rejection is a decision, not a failure.
inline bool refused(uavkf::Status s) {
  return s == uavkf::Status::InvalidInput || s == uavkf::Status::NumericalFailure;
}

/// Marks the benchmark failed if the filter refused any step or the belief is not finite, so a
/// diverging configuration cannot pass for a fast one; sets steps/s.
template <class Belief>
void finish(benchmark::State& state, long failures, const Belief& b) {
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  if (failures > 0) {
    state.SkipWithError(("filter refused " + std::to_string(failures) + " steps").c_str());
  } else if (!covariance_of(b).allFinite() || !b.mean.allFinite()) {
    state.SkipWithError("belief is not finite");
  }
}

/// Keeps the compiler from eliding the work on the belief.
template <class Belief>
inline void keep(Belief& b) {
  benchmark::DoNotOptimize(b);
  benchmark::ClobberMemory();
}

/// Registers a benchmark reported in nanoseconds (main.cpp sets the default minimum time).
template <class Fn>
benchmark::internal::Benchmark* add(const std::string& name, Fn fn) {
  return benchmark::RegisterBenchmark(name.c_str(), fn)->Unit(benchmark::kNanosecond);
}

enum class Op {
  Step,              ///< predict + batch update
  Predict,           ///< predict only
  Update,            ///< batch update only
  SequentialStep,    ///< predict + sequential update
  SequentialUpdate,  ///< sequential update only
};

/// Times `op` of filter `f` from belief `b`, cycling through the measurement ring `zs`, with
/// the correction policy `policy` (its state carried across the steps, as in use).
/// Update-only benchmarks restart from the same predicted belief every 64 updates (an
/// amortised copy), so the covariance does not shrink towards zero over millions of updates;
/// predict-only benchmarks need no reset since the benchmark process models are stable.
template <Op op, class Filter, class Belief, class Hm, class Z, class Rm, class Policy = uavkf::Standard>
void run_filter(benchmark::State& state, const Filter& f, Belief b, const Hm& h, const std::vector<Z>& zs,
                const Rm& R, Policy policy = {}) {
  constexpr bool kPredict = op != Op::Update && op != Op::SequentialUpdate;
  constexpr bool kUpdate = op != Op::Predict;
  constexpr bool kSequential = op == Op::SequentialStep || op == Op::SequentialUpdate;
  long failures = 0;
  long linearisations = 0;
  std::size_t i = 0;
  auto step = [&](bool predict, bool update) {
    if (predict) failures += refused(f.predict(b, kDt));
    if (update) {
      if constexpr (kSequential) {
        failures += refused(f.update_sequential(b, h, zs[i], R, policy).status);
      } else {
        const auto report = f.update(b, h, zs[i], R, policy);
        failures += refused(report.status);
        linearisations += report.iterations;
      }
    }
    i = next(i);
  };
  for (int k = 0; k < kWarmup; ++k) step(true, true);
  if (!kPredict) step(true, false);
  const Belief start = b;
  failures = 0;
  linearisations = 0;
  for (auto _ : state) {
    if constexpr (!kPredict) {
      if ((i & 63) == 0) b = start;
    }
    step(kPredict, kUpdate);
    keep(b);
  }
  if (kUpdate && !kSequential && f.iterations() > 1)
    state.counters["linearisations"] =
        benchmark::Counter(static_cast<double>(linearisations), benchmark::Counter::kAvgIterations);
  finish(state, failures, b);
}

}  // namespace uavkf_bench
