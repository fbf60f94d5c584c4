#include "demo_cases.hpp"

#include <numbers>

#include "run_filter.hpp"
#include "simulation.hpp"

namespace uavkf::app {
namespace {

// A target ~100 m from a sensor at the origin, heading north at 5 m/s, for 200 steps of 0.1 s.
// The filters are given the true process model and noise.
Scenario tracking_scenario() {
  const State mean{100.0, 0.0, 0.0, 5.0};                // m, m/s
  const Vec<4> sigma{5.0, 5.0, 2.0, 2.0};                // m, m/s
  return {Model{.q = 0.5}, {mean, sigma.cwiseAbs2().asDiagonal()}, 0.1, 200};
}

SqrtGaussian<State> square_root(const Gaussian<State>& b) { return {b.mean, cholesky(b.cov)}; }

CaseResult constant_velocity_case(const DemoOptions& o) {
  constexpr double kSigma = 1.0;  // m, per axis
  const Scenario s = tracking_scenario();
  const PositionMeasurement<kAxes> h;
  const auto data = simulate(s, h, Mat<2, 2>(kSigma * kSigma * Mat<2, 2>::Identity()), o.runs,
                             o.seed);
  const Model& m = s.truth;
  return {"constant-velocity tracking", o.runs, s.steps, kDof<State>, h.kDim,
          {run_filter("KF", Kf{m}, s.prior, h, data),
           run_filter("EKF", Ekf{m}, s.prior, h, data),
           run_filter("UKF", Ukf{m}, s.prior, h, data),
           run_filter("SR-UKF", SrUkf{m}, square_root(s.prior), h, data)}};
}

CaseResult range_bearing_case(const DemoOptions& o) {
  constexpr double kRangeSigma = 1.0;                             // m
  constexpr double kBearingSigma = 0.5 * std::numbers::pi / 180;  // rad
  const Scenario s = tracking_scenario();
  const RangeBearing h;  // sensor at the origin
  const Vec<2> sigma{kRangeSigma, kBearingSigma};
  const auto data = simulate(s, h, Mat<2, 2>(sigma.cwiseAbs2().asDiagonal()), o.runs, o.seed);
  const Model& m = s.truth;
  return {"range-bearing tracking", o.runs, s.steps, kDof<State>, h.kDim,
          {run_filter("EKF", Ekf{m}, s.prior, h, data),
           run_filter("IEKF", Ekf{m, EkfOptions{.iterations = 5}}, s.prior, h, data),
           run_filter("UKF", Ukf{m}, s.prior, h, data),
           run_filter("SR-UKF", SrUkf{m}, square_root(s.prior), h, data)}};
}

}  // namespace

std::vector<CaseResult> run_demo(const DemoOptions& options) {
  return {constant_velocity_case(options), range_bearing_case(options)};
}

}  // namespace uavkf::app
