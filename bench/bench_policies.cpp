// The cost of each robust and adaptive correction policy over the standard update: one
// predict + update step of the 3-D constant-velocity problem (n = 6, m = 3, position fixes)
// with the KF and the UKF, every policy on the same clean measurement ring, in one run so the
// ratios against "standard" are like for like. Iterative policies (Huber, Student-t, VB)
// cost more when outliers make them iterate longer; clean data gives their usual cost.
#include <string>

#include "common.hpp"

namespace uavkf_bench {
namespace {

using namespace uavkf;

constexpr int kAxes = 3;

struct PolicyProblem {
  ConstantVelocity<kAxes> model{0.5};
  Mat<kAxes, kAxes> R = 0.25 * Mat<kAxes, kAxes>::Identity();
  Gaussian<Vec<2 * kAxes>> prior{Vec<2 * kAxes>::Zero(), Mat<2 * kAxes, 2 * kAxes>::Identity()};
  std::vector<Vec<kAxes>> z;
  PolicyProblem() {
    std::mt19937_64 rng(4242);
    const auto F = model.F(kDt);
    const auto Q = model.Q(kDt);
    Vec<2 * kAxes> x = Vec<2 * kAxes>::Zero();
    for (std::size_t k = 0; k < kRing; ++k) {
      x = F * x + sample<2 * kAxes>(rng, Q);
      z.push_back(x.head<kAxes>() + sample<kAxes>(rng, R));
    }
  }
};

const PolicyProblem& problem() {
  static const PolicyProblem p;
  return p;
}

template <class Filter, class Policy>
void step(benchmark::State& state, Policy policy) {
  const auto& p = problem();
  run_filter<Op::Step>(state, Filter(p.model), p.prior, PositionMeasurement<kAxes>{}, p.z, p.R, policy);
}

template <class Filter>
void register_policies(const std::string& filter) {
  const std::string base = "Policy/" + filter + "/";
  add(base + "standard", [](benchmark::State& s) { step<Filter>(s, Standard{}); });
  add(base + "chi_square_gate", [](benchmark::State& s) { step<Filter>(s, ChiSquareGate{}); });
  add(base + "huber", [](benchmark::State& s) { step<Filter>(s, HuberWeighting{}); });
  add(base + "student_t", [](benchmark::State& s) { step<Filter>(s, StudentTWeighting{}); });
  add(base + "hajiyev_soken", [](benchmark::State& s) { step<Filter>(s, FaultNoiseScaling{}); });
  add(base + "sage_husa", [](benchmark::State& s) { step<Filter>(s, SageHusaNoise<kAxes>{}); });
  add(base + "covariance_matching",
      [](benchmark::State& s) { step<Filter>(s, CovarianceMatchingNoise<kAxes>{}); });
  add(base + "vb_adaptive", [](benchmark::State& s) { step<Filter>(s, VbAdaptiveNoise<kAxes>{}); });
  add(base + "huber_sage_husa",
      [](benchmark::State& s) { step<Filter>(s, RobustAdaptive<SageHusaNoise<kAxes>, HuberWeighting>{}); });
}

const bool registered = [] {
  register_policies<Kf<ConstantVelocity<kAxes>>>("KF");
  register_policies<Ukf<ConstantVelocity<kAxes>>>("UKF");
  return true;
}();

}  // namespace
}  // namespace uavkf_bench
