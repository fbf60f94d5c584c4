#pragma once
// The tracking Monte Carlo: a planar constant-velocity target whose process noise is drawn
// exactly from Q(dt), and measurements z = h(x) + v, v ~ N(0, R), optionally contaminated by
// outliers. Seeded and deterministic; a dataset is generated once, so every filter run on it
// sees identical truth and measurement sequences. Used by `uavkf compare` (the tracking cases)
// and by the filter tests.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "uavkf/core/gaussian.hpp"
#include "uavkf/eval/gaussian_sampler.hpp"
#include "uavkf/models/constant_velocity.hpp"

namespace uavkf::eval {

using TrackingModel = ConstantVelocity<2>;
using TrackingState = TrackingModel::State;  ///< [x, y, vx, vy] (m, m/s)

struct TrackingScenario {
  TrackingModel truth;            ///< process model that generates the truth
  Gaussian<TrackingState> prior;  ///< x_0 ~ prior; every filter starts from it
  double dt;                      ///< s
  int steps;                      ///< predict + update cycles per run
};

template <int M>
struct TrackingRun {
  std::vector<TrackingState> truth;  ///< x_1 .. x_T
  std::vector<Vec<M>> z;             ///< z_k = h(x_k) + v_k (NaN rows: lost, set by a caller)
};

template <int M>
struct TrackingDataset {
  double dt;
  int steps;
  Mat<M, M> R;  ///< the R the filters are told (the truth's unless a caller changes it)
  std::vector<TrackingRun<M>> runs;
};

/// Measurements replaced by outliers: with probability `rate`, z = h(x) + a vector of norm
/// `sigmas` standard deviations (of the first axis) in a uniformly random direction.
struct Contamination {
  double rate = 0.0;
  double sigmas = 20.0;
};

/// `runs` runs of `s` measured by h with noise R, from `seed`. The Gaussian draws (x_0, the
/// process noise, the measurement noise, in that order per step) come from one stream; the
/// outliers from two streams of their own, so a contaminated dataset has the clean one's
/// truth and noise. std::invalid_argument when P_0, Q(dt) or R is not positive definite.
template <class Hm>
[[nodiscard]] TrackingDataset<Hm::kDim> simulate_tracking(const TrackingScenario& s, const Hm& h,
                                                          const Mat<Hm::kDim, Hm::kDim>& R, int runs,
                                                          std::uint64_t seed, Contamination outliers = {}) {
  constexpr int M = Hm::kDim;
  const CovOf<TrackingState> L_P0 = cholesky_factor(s.prior.cov);
  const CovOf<TrackingState> L_Q = cholesky_factor(s.truth.Q(s.dt));
  const Mat<M, M> L_R = cholesky_factor(R);
  GaussianSampler draw(seed);
  std::mt19937_64 outlier_rng(seed ^ 0x9e3779b97f4a7c15ULL);
  GaussianSampler outlier_direction(seed ^ 0x6a09e667f3bcc909ULL);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const Mat<M, M> I = Mat<M, M>::Identity();
  TrackingDataset<M> data{s.dt, s.steps, R, std::vector<TrackingRun<M>>(runs)};
  for (TrackingRun<M>& run : data.runs) {
    run.truth.reserve(s.steps);
    run.z.reserve(s.steps);
    TrackingState x = s.prior.mean + draw(L_P0);
    for (int k = 0; k < s.steps; ++k) {
      x = s.truth(x, s.dt) + draw(L_Q);
      run.truth.push_back(x);
      Vec<M> z = h(x) + draw(L_R);
      if (outliers.rate > 0.0 && uniform(outlier_rng) < outliers.rate) {
        z = h(x) + outliers.sigmas * std::sqrt(R(0, 0)) * outlier_direction(I).normalized();
      }
      run.z.push_back(z);
    }
  }
  return data;
}

}  // namespace uavkf::eval
