#pragma once
// Monte Carlo data for the demo cases: constant-velocity truth whose process noise is drawn
// exactly from Q(dt), and measurements z = h(x) + v, v ~ N(0, R). A dataset is generated once
// per case, so every filter sees identical truth and measurement sequences.
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>

#include "uavkf/uavkf.hpp"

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
  Mat<M, M> R;
  std::vector<Run<M>> runs;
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
                           int runs, std::uint64_t seed) {
  const CovOf<State> L_P0 = cholesky(s.prior.cov);
  const CovOf<State> L_Q = cholesky(s.truth.Q(s.dt));
  const Mat<Hm::kDim, Hm::kDim> L_R = cholesky(R);
  GaussianSampler draw(seed);
  Dataset<Hm::kDim> data{s.dt, s.steps, R, std::vector<Run<Hm::kDim>>(runs)};
  for (Run<Hm::kDim>& run : data.runs) {
    run.truth.reserve(s.steps);
    run.z.reserve(s.steps);
    State x = s.prior.mean + draw(L_P0);
    for (int k = 0; k < s.steps; ++k) {
      x = s.truth(x, s.dt) + draw(L_Q);
      run.truth.push_back(x);
      run.z.push_back(h(x) + draw(L_R));
    }
  }
  return data;
}

}  // namespace uavkf::app
