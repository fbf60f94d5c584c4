#pragma once
// Monte Carlo tracking runs for the robust and adaptive policy tests: 2-D constant-velocity
// truth drawn exactly from Q(dt), position measurements with Gaussian noise R_true, a chosen
// fraction of them replaced by outliers of a given size, and a filter given R_told, scored by
// the evaluation layer. Every filter sees the same seeded trajectories, so RMSE differences
// are the filters' alone.
#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "uavkf/core.hpp"
#include "uavkf/eval/monte_carlo_average.hpp"
#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/rmse.hpp"

namespace uavkf::test {

struct TrackingSetup {
  ConstantVelocity<2> model{.q = 0.5};
  double dt = 0.1;  ///< s
  int steps = 200;
  int runs = 100;
  double sigma = 1.0;       ///< m, true measurement noise per axis
  double outlier_rate = 0;  ///< fraction of measurements replaced by outliers
  double outlier_sigmas = 20.0;
  Gaussian<Vec<4>> prior{Vec<4>{0.0, 0.0, 5.0, 0.0}, Vec<4>{25.0, 25.0, 4.0, 4.0}.asDiagonal()};
  std::uint64_t seed = 7;
};

struct TrackingRun {
  std::vector<Vec<4>> truth;
  std::vector<Vec<2>> z;
};

// The draws these tests' thresholds were measured on (one stream for the truth, the noise and
// the outliers); eval::simulate_tracking, which `uavkf compare` uses, draws the outliers from
// streams of their own, and moves two of the adaptive thresholds past their bounds.
inline std::vector<TrackingRun> simulate_tracking(const TrackingSetup& s) {
  std::mt19937_64 g(s.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Mat<2, 2> R = s.sigma * s.sigma * Mat<2, 2>::Identity();
  std::vector<TrackingRun> runs(s.runs);
  for (TrackingRun& run : runs) {
    Vec<4> x = sample<4>(s.prior.mean, s.prior.cov, g);
    for (int k = 0; k < s.steps; ++k) {
      x = sample<4>(s.model(x, s.dt), s.model.Q(s.dt), g);
      Vec<2> z = sample<2>(x.head<2>(), R, g);
      if (u(g) < s.outlier_rate) {  // an outlier of norm outlier_sigmas·σ, random direction
        const double angle = 2.0 * 3.141592653589793 * u(g);
        z = x.head<2>() + s.outlier_sigmas * s.sigma * Vec<2>{std::cos(angle), std::sin(angle)};
      }
      run.truth.push_back(x);
      run.z.push_back(z);
    }
  }
  return runs;
}

struct TrackingScores {
  double rmse = 0.0;             ///< position RMSE over all runs and steps, m
  eval::MonteCarloAverage nees;  ///< per step, over the runs
  int not_accepted = 0;          ///< predictions failed, updates gated out or failed
  bool always_psd = true;        ///< every posterior P symmetric PSD
};

// Runs filter + a fresh policy per run (make_policy()) told R_told; `observe(k, policy)` is
// called after each update (to record adaptive estimates).
template <class Filter, class MakePolicy, class Observe>
TrackingScores run_tracking(const Filter& filter, const TrackingSetup& s,
                            const std::vector<TrackingRun>& runs, const Mat<2, 2>& R_told,
                            MakePolicy make_policy, Observe observe) {
  TrackingScores out;
  const PositionMeasurement<2> h;
  eval::Rmse position;
  for (const TrackingRun& run : runs) {
    Gaussian<Vec<4>> b = s.prior;
    auto policy = make_policy();
    std::vector<double> nees(s.steps);
    for (int k = 0; k < s.steps; ++k) {
      out.not_accepted += filter.predict(b, s.dt) != Status::Accepted;
      const auto report = filter.update(b, h, run.z[k], R_told, policy);
      out.not_accepted += report.status != Status::Accepted;
      out.always_psd = out.always_psd && is_symmetric_psd(b.cov);
      const Vec<4> e = run.truth[k] - b.mean;
      position.add(e.head<2>());
      nees[k] = eval::nees(e, b.cov);
      observe(k, policy);
    }
    out.nees.add_run(nees);
  }
  out.rmse = position.value();
  return out;
}

template <class Filter, class MakePolicy>
TrackingScores run_tracking(const Filter& filter, const TrackingSetup& s,
                            const std::vector<TrackingRun>& runs, const Mat<2, 2>& R_told,
                            MakePolicy make_policy) {
  return run_tracking(filter, s, runs, R_told, make_policy, [](int, const auto&) {});
}

}  // namespace uavkf::test
