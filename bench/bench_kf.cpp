// Linear Kalman filter (uavkf::Kf): one predict+update step at three sizes, fixed-size against
// Eigen::Dynamic on the very same matrices, predict-only and update-only at n=6/m=3, and the
// sequential update against the batch one. The UKF on the same problems twice: given the
// models (it takes their matrices: the unscented transform of a linear map is exact) and with
// the models' matrices hidden (sigma points through them), the cost of the sigma points.
#include <memory>
#include <string>

#include "common.hpp"

namespace uavkf_bench {
namespace {

using uavkf::Dynamic;
using uavkf::Gaussian;
using uavkf::Kf;
using uavkf::LinearObservation;
using uavkf::LinearProcess;
using uavkf::MatX;
using uavkf::VecX;

std::string size_tag(int n, int m) { return "n" + std::to_string(n) + "_m" + std::to_string(m); }

template <int N, int M, Op op>
void kf_fixed(benchmark::State& state) {
  const auto& p = linear_problem<N, M>();
  const Kf<LinearProcess<N>> kf(LinearProcess<N>{p.F, p.Q});
  const LinearObservation<M, N> h{p.H};
  run_filter<op>(state, kf, Gaussian<Vec<N>>{p.x0, p.P0}, h, p.z, p.R);
}

template <int N, int M>
void ukf_linear(benchmark::State& state) {
  const auto& p = linear_problem<N, M>();
  const uavkf::Ukf<LinearProcess<N>> ukf(LinearProcess<N>{p.F, p.Q});
  run_filter<Op::Step>(state, ukf, Gaussian<Vec<N>>{p.x0, p.P0}, LinearObservation<M, N>{p.H}, p.z, p.R);
}

template <int N, int M>
void ukf_sigma_points(benchmark::State& state) {
  const auto& p = linear_problem<N, M>();
  const uavkf::Ukf<uavkf::SigmaPointsOnlyProcess<LinearProcess<N>>> ukf({LinearProcess<N>{p.F, p.Q}});
  run_filter<Op::Step>(
      state, ukf, Gaussian<Vec<N>>{p.x0, p.P0},
      uavkf::SigmaPointsOnlyMeasurement<LinearObservation<M, N>>{LinearObservation<M, N>{p.H}}, p.z, p.R);
}

template <int N, int M, Op op>
void kf_dynamic(benchmark::State& state) {
  const DynamicProblem p(linear_problem<N, M>());
  const Kf<LinearProcess<Dynamic>> kf(LinearProcess<Dynamic>{p.F, p.Q});
  const LinearObservation<Dynamic, Dynamic> h{p.H};
  run_filter<op>(state, kf, Gaussian<VecX>{p.x0, p.P0}, h, p.z, p.R);
}

/// Constant velocity in D dimensions with a position fix (n = 2D, m = D): the models' own
/// F(dt), Q(dt) and H() rather than stored matrices.
template <int D>
struct CvProblem {
  uavkf::ConstantVelocity<D> model{0.5};
  Mat<D, D> R;
  Vec<2 * D> x0;
  Mat<2 * D, 2 * D> P0 = Mat<2 * D, 2 * D>::Identity();
  std::vector<Vec<D>> z;
  explicit CvProblem(unsigned seed) {
    std::mt19937_64 rng(seed);
    R = random_pd<D>(rng, 0.25);
    const Mat<2 * D, 2 *D> F = model.F(kDt), Q = model.Q(kDt);
    Vec<2 * D> x = Vec<2 * D>::Zero();
    x0 = x;
    for (std::size_t k = 0; k < kRing; ++k) {
      x = F * x + sample<2 * D>(rng, Q);
      z.push_back(x.template head<D>() + sample<D>(rng, R));
    }
  }
};

template <int D>
void kf_cv(benchmark::State& state) {
  static const CvProblem<D> p(77u + D);
  const Kf<uavkf::ConstantVelocity<D>> kf(p.model);
  run_filter<Op::Step>(state, kf, Gaussian<Vec<2 * D>>{p.x0, p.P0}, uavkf::PositionMeasurement<D>{}, p.z,
                       p.R);
}

template <int N, int M>
void register_sizes() {
  const std::string tag = size_tag(N, M);
  add("KF/fixed/" + tag, kf_fixed<N, M, Op::Step>);
  add("KF/dynamic/" + tag, kf_dynamic<N, M, Op::Step>);
  add("UKF/linear/" + tag, ukf_linear<N, M>);
  add("UKF/sigma_points/" + tag, ukf_sigma_points<N, M>);
}

template <int N, int M>
void register_operations() {
  const std::string tag = size_tag(N, M);
  add("KF/fixed/" + tag + "/predict", kf_fixed<N, M, Op::Predict>);
  add("KF/fixed/" + tag + "/update", kf_fixed<N, M, Op::Update>);
  add("KF/fixed/" + tag + "/update_sequential", kf_fixed<N, M, Op::SequentialUpdate>);
  add("KF/fixed_sequential/" + tag, kf_fixed<N, M, Op::SequentialStep>);
  add("KF/dynamic/" + tag + "/predict", kf_dynamic<N, M, Op::Predict>);
  add("KF/dynamic/" + tag + "/update", kf_dynamic<N, M, Op::Update>);
}

const bool registered = [] {
  register_sizes<4, 2>();
  register_sizes<6, 3>();
  register_sizes<15, 6>();
  add("KF/constant_velocity/n4_m2", kf_cv<2>);
  add("KF/constant_velocity/n6_m3", kf_cv<3>);
  register_operations<6, 3>();
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
