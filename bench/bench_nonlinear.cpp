// Nonlinear filters on one problem: a planar constant-velocity target (ConstantVelocity<2>,
// state [px, py, vx, vy]) tracked by range and bearing from a sensor at the origin, well away
// from the target. The true target circles (200, 100) m at radius 50 m once per kRing steps, so
// the measurement ring is periodic and consistent with the model (a slow turn is within its
// process noise); ranges are 170-270 m.
#include <cmath>
#include <numbers>

#include "common.hpp"

namespace uavkf_bench {
namespace {

using uavkf::ConstantVelocity;
using uavkf::Gaussian;
using uavkf::RangeBearing;
using uavkf::SqrtGaussian;
using State = Vec<4>;

struct RangeBearingProblem {
  ConstantVelocity<2> model{0.5};
  RangeBearing sensor;                                    // at the origin
  Mat<2, 2> R = Vec<2>(1.0, 0.005 * 0.005).asDiagonal();  // 1 m, 5 mrad
  State x0;
  Mat<4, 4> P0 = Vec<4>(10.0, 10.0, 1.0, 1.0).asDiagonal();
  std::vector<Vec<2>> z;

  RangeBearingProblem() {
    std::mt19937_64 rng(2024);
    const double w = 2.0 * std::numbers::pi / (kRing * kDt), r = 50.0;
    auto truth = [&](double t) {
      return State(200.0 + r * std::cos(w * t), 100.0 + r * std::sin(w * t), -r * w * std::sin(w * t),
                   r * w * std::cos(w * t));
    };
    x0 = truth(0.0);
    for (std::size_t k = 0; k < kRing; ++k) {
      // Step k of run_filter uses z[k] after predicting to time (k + 1) dt.
      const Vec<2> clean = sensor(truth((double(k) + 1.0) * kDt));
      const Vec<2> noisy = clean + sample<2>(rng, R);
      z.emplace_back(noisy(0), uavkf::wrap_angle(noisy(1)));
    }
  }
};

const RangeBearingProblem& problem() {
  static const RangeBearingProblem p;
  return p;
}

void ekf(benchmark::State& state, int iterations) {
  const auto& p = problem();
  const uavkf::Ekf<ConstantVelocity<2>> f(p.model, uavkf::EkfOptions{iterations});
  run_filter<Op::Step>(state, f, Gaussian<State>{p.x0, p.P0}, p.sensor, p.z, p.R);
}

void ukf(benchmark::State& state) {
  const auto& p = problem();
  const uavkf::Ukf<ConstantVelocity<2>> f(p.model);
  run_filter<Op::Step>(state, f, Gaussian<State>{p.x0, p.P0}, p.sensor, p.z, p.R);
}

void sr_ukf(benchmark::State& state) {
  const auto& p = problem();
  const uavkf::SrUkf<ConstantVelocity<2>> f(p.model);
  const Mat<4, 4> L = p.P0.llt().matrixL();
  run_filter<Op::Step>(state, f, SqrtGaussian<State>{p.x0, L}, p.sensor, p.z, p.R);
}

void ekf_update(benchmark::State& state) {
  const auto& p = problem();
  const uavkf::Ekf<ConstantVelocity<2>> f(p.model);
  run_filter<Op::Update>(state, f, Gaussian<State>{p.x0, p.P0}, p.sensor, p.z, p.R);
}

const bool registered = [] {
  add("EKF/range_bearing", [](benchmark::State& s) { ekf(s, 1); });
  add("IEKF3/range_bearing", [](benchmark::State& s) { ekf(s, 3); });
  add("UKF/range_bearing", ukf);
  add("SR-UKF/range_bearing", sr_ukf);
  add("EKF/range_bearing/update", ekf_update);
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
