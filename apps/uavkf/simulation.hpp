#pragma once
// Monte Carlo data for the demo cases: constant-velocity truth whose process noise is drawn
// exactly from Q(dt), and measurements z = h(x) + v, v ~ N(0, R). A dataset is generated once
// per case, so every filter sees identical truth and measurement sequences.
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>

#include "uavkf/core.hpp"

namespace uavkf::app {

inline constexpr int kAxes = 2;  ///< planar motion
using Model = ConstantVelocity<kAxes>;
using State = Model::State;

struct Scenario {
  Model truth;            ///< process model that generates the truth
  Gaussian<State> prior;  ///< x_0 ~ prior; every filter starts from it
  double dt;              ///< s
  int steps;              ///< predict + update cycles per run
};

template <int M> struct Run {
  std::vector<State> truth;  ///< x_1 .. x_T
  std::vector<Vec<M>> z;     ///< z_k = h(x_k) + v_k
};

template <int M> struct Dataset {
  double dt;
  int steps;
  Mat<M, M> R;  ///< the R the filters are told (the truth's unless a case says otherwise)
  std::vector<Run<M>> runs;
};

/// Measurements replaced by outliers: with probability `rate`, z = h(x) + a vector of norm
/// `sigmas` standard deviations (of the first axis) in a uniformly random direction.
struct Contamination {
  double rate = 0.0;
  double sigmas = 20.0;
};

/// Lower Cholesky factor of a covariance; throws when it is not positive definite.
template <int N> Mat<N, N> cholesky(const Mat<N, N>& A) {
  Eigen::LLT<Mat<N, N>> llt;
  if (!factor_llt(A, llt)) throw std::invalid_argument("covariance is not positive definite");
  return llt.matrixL();
}

/// Samples of N(0, L Lᵀ) as L w, w ~ N(0, I), from a seeded std::mt19937_64.
class GaussianSampler {
 public:
  explicit GaussianSampler(std::uint64_t seed) : rng_(seed) {}
  template <int N> Vec<N> operator()(const Mat<N, N>& L) {
    Vec<N> w;
    for (double& wi : w) wi = normal_(rng_);
    return L * w;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

template <class Hm>
Dataset<Hm::kDim> simulate(const Scenario& s, const Hm& h, const Mat<Hm::kDim, Hm::kDim>& R,
                           int runs, std::uint64_t seed, Contamination outliers = {}) {
  const CovOf<State> L_P0 = cholesky(s.prior.cov);
  const CovOf<State> L_Q = cholesky(s.truth.Q(s.dt));
  const Mat<Hm::kDim, Hm::kDim> L_R = cholesky(R);
  GaussianSampler draw(seed);
  // Outliers draw from their own streams, so a contaminated dataset has the clean one's truth.
  std::mt19937_64 outlier_rng(seed ^ 0x9e3779b97f4a7c15ULL);
  GaussianSampler outlier_direction(seed ^ 0x6a09e667f3bcc909ULL);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const Mat<Hm::kDim, Hm::kDim> I = Mat<Hm::kDim, Hm::kDim>::Identity();
  Dataset<Hm::kDim> data{s.dt, s.steps, R, std::vector<Run<Hm::kDim>>(runs)};
  for (Run<Hm::kDim>& run : data.runs) {
    run.truth.reserve(s.steps);
    run.z.reserve(s.steps);
    State x = s.prior.mean + draw(L_P0);
    for (int k = 0; k < s.steps; ++k) {
      x = s.truth(x, s.dt) + draw(L_Q);
      run.truth.push_back(x);
      Vec<Hm::kDim> z = h(x) + draw(L_R);
      if (outliers.rate > 0.0 && uniform(outlier_rng) < outliers.rate) {
        z = h(x) + outliers.sigmas * std::sqrt(R(0, 0)) * outlier_direction(I).normalized();
      }
      run.z.push_back(z);
    }
  }
  return data;
}

}  // namespace uavkf::app
