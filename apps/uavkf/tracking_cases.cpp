#include "tracking_cases.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <numbers>
#include <stdexcept>

#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/rmse.hpp"
#include "uavkf/eval/run_consistency.hpp"
#include "uavkf/eval/tracking_monte_carlo.hpp"
#include "uavkf/uavkf.hpp"

namespace uavkf::app {
namespace {

constexpr int kAxes = 2;  // planar motion
using Model = eval::TrackingModel;
using State = eval::TrackingState;
using Scenario = eval::TrackingScenario;
template <int M>
using Dataset = eval::TrackingDataset<M>;
using eval::EstimatorFamily;

// A target ~100 m from a sensor at the origin, heading north at 5 m/s, for 200 steps of 0.1 s.
// The filters are given the true process model and noise unless a case says otherwise.
Scenario tracking_scenario() {
  const State mean{100.0, 0.0, 0.0, 5.0};  // m, m/s
  const Vec<4> sigma{5.0, 5.0, 2.0, 2.0};  // m, m/s
  return {Model{.q = 0.5}, {mean, sigma.cwiseAbs2().asDiagonal()}, 0.1, 200};
}

constexpr double kPositionSigma = 1.0;  // m, per axis

SqrtGaussian<State> square_root(const Gaussian<State>& b) { return {b.mean, eval::cholesky_factor(b.cov)}; }

/// Scores one run step by step (and keeps the trace when asked).
class RunScorer {
 public:
  RunScorer(int steps, bool with_trace) : consistency_(kDof<State>) {
    if (with_trace) {
      trace_.emplace();
      trace_->components = {"x (m)", "y (m)"};
      trace_->truth.resize(2);
      trace_->estimate.resize(2);
      trace_->sigma.resize(2);
      for (auto* v : {&trace_->truth, &trace_->estimate, &trace_->sigma})
        for (auto& c : *v) c.reserve(steps);
    }
  }
  /// nis: NaN when the step had no measurement.
  void add(double t, const State& truth, const State& mean, const CovOf<State>& P, double nis,
           const Vec<2>& z) {
    const TangentOf<State> e = boxminus(truth, mean);
    position_.add(e.segment<kAxes>(Model::kPos));
    const double nees = eval::nees(e, P);
    consistency_.add_nees(nees);
    consistency_.add_nis(nis);
    if (trace_) {
      trace_->t_s.push_back(t);
      for (int i = 0; i < 2; ++i) {
        trace_->truth[i].push_back(truth(Model::kPos + i));
        trace_->estimate[i].push_back(mean(Model::kPos + i));
        trace_->sigma[i].push_back(std::sqrt(P(Model::kPos + i, Model::kPos + i)));
      }
      trace_->nees.push_back(nees);
      trace_->nis.push_back(nis);
      trace_->measurements.push_back({z(0), z(1)});
    }
  }
  RunOutput result(std::chrono::nanoseconds filter_time, int rejected) && {
    RunOutput out;
    out.metrics.rmse = position_.value();
    record_consistency(consistency_, out.metrics);
    out.metrics.ns_per_step = static_cast<double>(filter_time.count()) / consistency_.steps();
    out.metrics.steps = consistency_.steps();
    out.metrics.rejected = rejected;
    out.trace = std::move(trace_);
    return out;
  }

 private:
  eval::Rmse position_;
  eval::RunConsistency consistency_;
  std::optional<Trace> trace_;
};

// What a run scores of a belief: the Gaussian itself, or an IMM's combined estimate.
template <class Belief>
const Belief& estimate_of(const Belief& b) {
  return b;
}
template <ManifoldState X, int K>
Gaussian<X> estimate_of(const ImmBelief<X, K>& b) {
  return b.combined();
}

// The NIS of an update: an IMM's is the mode-matched ones weighted by the mode probabilities
// after the update.
template <int M>
double nis_of(const UpdateReport<M>& r, const auto&) {
  return r.nis;
}
template <int M, int K, ManifoldState X>
double nis_of(const ImmUpdateReport<M, K>& r, const ImmBelief<X, K>& b) {
  double nis = 0.0;
  for (int j = 0; j < K; ++j) nis += b.probabilities(j) * r.modes[j].nis;
  return nis;
}

/// Filtering (causal, the default) or fixed-interval RTS smoothing of the whole run
/// (filters/rts_smoother.hpp: every estimate then uses every measurement of the run).
enum class Pass { kFilter, kSmooth };

/// One seeded run of a filter: each step predicts by dt and updates with z_k (no update where
/// z_k was lost: NaN). Policies with a fading factor (AdaptiveFading) inflate the prior before
/// each prediction. Only the filter loop (and the smoother's backward pass) is timed; scoring
/// runs afterwards.
template <Pass kPass = Pass::kFilter, class Filter, class Belief, class Hm, class Policy = Standard>
RunOutput run_filter(const Filter& filter, const Belief& prior, const Hm& h, const Dataset<Hm::kDim>& data,
                     bool with_trace, Policy policy = {}) {
  const eval::TrackingRun<Hm::kDim>& run = data.runs.front();
  std::vector<Belief> posteriors(data.steps);
  std::vector<double> nis(data.steps, NAN);
  int rejected = 0;
  Belief b = prior;
  [[maybe_unused]] RtsSmoother<State> smoother;
  [[maybe_unused]] Belief prediction;
  [[maybe_unused]] CovOf<State> C_prev_next;
  if constexpr (kPass == Pass::kSmooth) smoother.start(prior);
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < data.steps; ++k) {
    if constexpr (requires { policy.factor(); }) apply_fading_memory(b, policy.factor());
    Status predicted;
    if constexpr (kPass == Pass::kSmooth) {
      predicted = filter.predict(b, data.dt, &C_prev_next);
      prediction = b;
    } else {
      predicted = filter.predict(b, data.dt);
    }
    rejected += predicted != Status::Accepted;
    if (all_finite(run.z[k])) {
      const auto report = filter.update(b, h, run.z[k], data.R, policy);
      rejected += report.status != Status::Accepted;
      nis[k] = nis_of(report, b);
    }
    if constexpr (kPass == Pass::kSmooth) smoother.add(prediction, C_prev_next, b);
    posteriors[k] = b;
  }
  if constexpr (kPass == Pass::kSmooth) {
    std::vector<Belief> smoothed;  // x_0 .. x_T
    if (smoother.smooth(smoothed) == Status::Accepted)
      std::copy(smoothed.begin() + 1, smoothed.end(), posteriors.begin());
    else
      ++rejected;  // the filtered estimates are scored
  }
  const auto elapsed = std::chrono::steady_clock::now() - start;
  RunScorer scorer(data.steps, with_trace);
  for (int k = 0; k < data.steps; ++k) {
    const Vec<2> z = run.z[k].template head<2>();
    const auto e = estimate_of(posteriors[k]);
    scorer.add((k + 1) * data.dt, run.truth[k], e.mean, e.covariance(), nis[k], z);
  }
  return std::move(scorer).result(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed), rejected);
}

using Runner = std::function<RunOutput(std::uint64_t seed, bool with_trace)>;

struct TrackingEstimator {
  std::string name;
  EstimatorFamily family;
  Runner run;
};

struct TrackingCase {
  std::string name;
  std::vector<TrackingEstimator> estimators;
};

Dataset<2> position_data(const Scenario& s, std::uint64_t seed, eval::Contamination outliers = {}) {
  return eval::simulate_tracking(s, PositionMeasurement<kAxes>{},
                                 Mat<2, 2>(kPositionSigma * kPositionSigma * Mat<2, 2>::Identity()), 1, seed,
                                 outliers);
}

// Nominal: the linear case where KF, EKF and UKF are one filter (the survey's baseline).
TrackingCase constant_velocity() {
  const Scenario s = tracking_scenario();
  const Model m = s.truth;
  const PositionMeasurement<kAxes> h;
  auto with = [s, h](auto filter, auto prior) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter(filter, prior, h, position_data(s, seed), trace);
    };
  };
  auto smoothed = [s, h](auto filter) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter<Pass::kSmooth>(filter, s.prior, h, position_data(s, seed), trace);
    };
  };
  return {"constant-velocity",
          {{"KF", EstimatorFamily::Kf, with(Kf{m}, s.prior)},
           {"EKF", EstimatorFamily::Ekf, with(Ekf{m}, s.prior)},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{m}, s.prior)},
           {"SR-UKF", EstimatorFamily::Ukf, with(SrUkf{m}, square_root(s.prior))},
           {"RTS-KF", EstimatorFamily::Smoother, smoothed(Kf{m})}}};
}

// Nonlinear: range and bearing from a sensor at the origin (EKF linearisation vs sigma points).
TrackingCase range_bearing() {
  const Scenario s = tracking_scenario();
  const Model m = s.truth;
  const RangeBearing h;
  const Vec<2> sigma{1.0, 0.5 * std::numbers::pi / 180};  // m, rad
  const Mat<2, 2> R = sigma.cwiseAbs2().asDiagonal();
  auto with = [s, h, R](auto filter, auto prior) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter(filter, prior, h, eval::simulate_tracking(s, h, R, 1, seed), trace);
    };
  };
  auto smoothed = [s, h, R](auto filter) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter<Pass::kSmooth>(filter, s.prior, h, eval::simulate_tracking(s, h, R, 1, seed), trace);
    };
  };
  return {"range-bearing",
          {{"EKF", EstimatorFamily::Ekf, with(Ekf{m}, s.prior)},
           {"IEKF", EstimatorFamily::Ekf, with(Ekf{m, EkfOptions{.iterations = 5}}, s.prior)},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{m}, s.prior)},
           {"SR-UKF", EstimatorFamily::Ukf, with(SrUkf{m}, square_root(s.prior))},
           {"RTS-EKF", EstimatorFamily::Smoother, smoothed(Ekf{m})},
           {"URTS-UKF", EstimatorFamily::Smoother, smoothed(Ukf{m})}}};
}

// 10% of the fixes replaced by 20σ outliers; the filters start at the sensor's accuracy, so an
// outlier is 20 prior-σ away from the start. Every filter is told the true R.
TrackingCase outliers() {
  Scenario s = tracking_scenario();
  s.prior.cov = Mat<4, 4>::Identity();
  const Model m = s.truth;
  const PositionMeasurement<kAxes> h;
  auto with = [s, h](auto filter, auto policy) {
    return [=](std::uint64_t seed, bool trace) {
      const eval::Contamination outliers{.rate = 0.1, .sigmas = 20.0};
      return run_filter(filter, s.prior, h, position_data(s, seed, outliers), trace, policy);
    };
  };
  return {"outliers",
          {{"KF", EstimatorFamily::Kf, with(Kf{m}, Standard{})},
           {"EKF", EstimatorFamily::Ekf, with(Ekf{m}, Standard{})},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{m}, Standard{})},
           {"Gated-KF", EstimatorFamily::Robust, with(Kf{m}, ChiSquareGate{})},
           {"Gated-UKF", EstimatorFamily::Robust, with(Ukf{m}, ChiSquareGate{})},
           {"Huber-KF", EstimatorFamily::Robust, with(Kf{m}, HuberWeighting{})},
           {"Huber-EKF", EstimatorFamily::Robust, with(Ekf{m}, HuberWeighting{})},
           {"Huber-UKF", EstimatorFamily::Robust, with(Ukf{m}, HuberWeighting{})},
           {"StudentT-KF", EstimatorFamily::Robust, with(Kf{m}, StudentTWeighting{})},
           {"StudentT-UKF", EstimatorFamily::Robust, with(Ukf{m}, StudentTWeighting{})},
           {"HajiyevSoken-KF", EstimatorFamily::Robust, with(Kf{m}, FaultNoiseScaling{})}}};
}

// Twice as long, every filter told R ten times too large: the fixed-noise filters
// over-smooth, the adaptive ones estimate R from the innovations. "KF (true R)" is the
// reference an adaptive filter can at best reach.
TrackingCase wrong_noise() {
  Scenario s = tracking_scenario();
  s.steps = 400;
  const Model m = s.truth;
  const PositionMeasurement<kAxes> h;
  using HuberSageHusa = RobustAdaptive<SageHusaNoise<2>, HuberWeighting>;
  auto with = [s, h](auto filter, auto policy, double told_factor = 10.0) {
    return [=](std::uint64_t seed, bool trace) {
      Dataset<2> data = position_data(s, seed);
      data.R *= told_factor;
      return run_filter(filter, s.prior, h, data, trace, policy);
    };
  };
  return {"wrong-noise",
          {{"KF", EstimatorFamily::Kf, with(Kf{m}, Standard{})},
           {"EKF", EstimatorFamily::Ekf, with(Ekf{m}, Standard{})},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{m}, Standard{})},
           {"SageHusa-KF", EstimatorFamily::Adaptive, with(Kf{m}, SageHusaNoise<2>{})},
           {"CovMatch-KF", EstimatorFamily::Adaptive, with(Kf{m}, CovarianceMatchingNoise<2>{})},
           {"VB-AKF", EstimatorFamily::Adaptive, with(Kf{m}, VbAdaptiveNoise<2>{})},
           {"AUKF", EstimatorFamily::AdaptiveUkf, with(Ukf{m}, SageHusaNoise<2>{})},
           {"Huber-SageHusa-KF", EstimatorFamily::RobustAdaptive, with(Kf{m}, HuberSageHusa{})},
           {"KF (true R)", EstimatorFamily::Kf, with(Kf{m}, Standard{}, 1.0)}}};
}

// 30% of the fixes lost at random and all of them for 4 s (steps 100-139): the filters
// coast on the model; a consistent filter's covariance grows to cover the drift.
TrackingCase data_loss() {
  const Scenario s = tracking_scenario();
  const Model m = s.truth;
  const PositionMeasurement<kAxes> h;
  auto data_of = [s](std::uint64_t seed) {
    Dataset<2> data = position_data(s, seed);
    std::mt19937_64 rng(seed ^ 0xbf58476d1ce4e5b9ULL);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < s.steps; ++k)
      if (u(rng) < 0.3 || (k >= 100 && k < 140)) data.runs.front().z[k].setConstant(NAN);
    return data;
  };
  auto with = [=](auto filter, auto prior, auto policy) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter(filter, prior, h, data_of(seed), trace, policy);
    };
  };
  // The smoother bridges the outage from both ends.
  auto smoothed = [=](auto filter) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter<Pass::kSmooth>(filter, s.prior, h, data_of(seed), trace);
    };
  };
  return {"data-loss",
          {{"KF", EstimatorFamily::Kf, with(Kf{m}, s.prior, Standard{})},
           {"EKF", EstimatorFamily::Ekf, with(Ekf{m}, s.prior, Standard{})},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{m}, s.prior, Standard{})},
           {"SR-UKF", EstimatorFamily::Ukf, with(SrUkf{m}, square_root(s.prior), Standard{})},
           {"Gated-KF", EstimatorFamily::Robust, with(Kf{m}, s.prior, ChiSquareGate{})},
           {"SageHusa-KF", EstimatorFamily::Adaptive, with(Kf{m}, s.prior, SageHusaNoise<2>{})},
           {"RTS-KF", EstimatorFamily::Smoother, smoothed(Kf{m})}}};
}

// An unmodelled manoeuvre: the truth's process noise is 100x what the filters are told (the
// survey's model error). Fading memory discounts the model; the IMM runs a quiet (the told q)
// and a manoeuvring mode (the true q) and weighs them by their innovations, switching with
// probability 0.05 per step; "KF (true q)" is the reference.
TrackingCase model_mismatch() {
  Scenario s = tracking_scenario();
  s.truth.q = 50.0;
  const Model told{.q = 0.5};
  const PositionMeasurement<kAxes> h;
  auto with = [s, h](auto filter, auto policy) {
    return [=](std::uint64_t seed, bool trace) {
      return run_filter(filter, s.prior, h, position_data(s, seed), trace, policy);
    };
  };
  return {"model-mismatch",
          {{"KF", EstimatorFamily::Kf, with(Kf{told}, Standard{})},
           {"EKF", EstimatorFamily::Ekf, with(Ekf{told}, Standard{})},
           {"UKF", EstimatorFamily::Ukf, with(Ukf{told}, Standard{})},
           {"Fading-KF", EstimatorFamily::Adaptive, with(Kf{told}, AdaptiveFading<2>{})},
           {"Fading-UKF", EstimatorFamily::Adaptive, with(Ukf{told}, AdaptiveFading<2>{})},
           {"Huber-KF", EstimatorFamily::Robust, with(Kf{told}, HuberWeighting{})},
           {"IMM-KF", EstimatorFamily::MultipleModel,
            [=](std::uint64_t seed, bool trace) {
              const Imm<Kf<Model>, 2> imm({Kf{told}, Kf{s.truth}}, Mat<2, 2>{{0.95, 0.05}, {0.05, 0.95}});
              return run_filter(imm, imm.initial_belief(s.prior, Vec<2>(0.5, 0.5)), h, position_data(s, seed),
                                trace);
            }},
           {"KF (true q)", EstimatorFamily::Kf, with(Kf{s.truth}, Standard{})}}};
}

// Uncertain parameters (Xie, Soh & de Souza 1994): the velocity decays or grows by up to 3% a
// step, v ← (1 + 0.03 f_k) v with an unknown f_k ∈ [−1, 1] drawn per step. The KF runs the
// nominal model; the guaranteed-cost filter bounds the error for every admissible f_k.
TrackingCase parameter_uncertainty() {
  const Scenario s = tracking_scenario();
  constexpr double kDelta = 0.03;
  const Model m = s.truth;
  UncertainLinearSystem<4, 2, 2> sys;
  sys.A = m.F(s.dt);
  sys.C = PositionMeasurement<kAxes>{}.H();
  sys.Q = m.Q(s.dt);
  sys.R = kPositionSigma * kPositionSigma * Mat<2, 2>::Identity();
  sys.H1.setZero();
  sys.H1.bottomRows<2>() = kDelta * Mat<2, 2>::Identity();
  sys.E.setZero();
  sys.E.rightCols<2>().setIdentity();
  sys.H2.setZero();
  auto data_of = [s, sys](std::uint64_t seed) {
    eval::GaussianSampler draw(seed);
    std::mt19937_64 rng(seed ^ 0x94d049bb133111ebULL);
    std::uniform_real_distribution<double> f(-1.0, 1.0);
    const CovOf<State> L_P0 = eval::cholesky_factor(s.prior.cov), L_Q = eval::cholesky_factor(sys.Q);
    const Mat<2, 2> L_R = eval::cholesky_factor(sys.R);
    Dataset<2> data{s.dt, s.steps, sys.R, std::vector<eval::TrackingRun<2>>(1)};
    State x = s.prior.mean + draw(L_P0);
    for (int k = 0; k < s.steps; ++k) {
      const Vec<2> F{f(rng), f(rng)};
      x = sys.A * x + sys.H1 * F.asDiagonal() * sys.E * x + draw(L_Q);
      data.runs[0].truth.push_back(x);
      data.runs[0].z.push_back(sys.C * x + draw(L_R));
    }
    return data;
  };
  const PositionMeasurement<kAxes> h;
  return {
      "parameter-uncertainty",
      {{"KF", EstimatorFamily::Kf,
        [=](std::uint64_t seed, bool trace) { return run_filter(Kf{m}, s.prior, h, data_of(seed), trace); }},
       {"GuaranteedCost-KF", EstimatorFamily::RobustParameters, [=](std::uint64_t seed, bool trace) {
          const Dataset<2> data = data_of(seed);
          const GuaranteedCostKf<4, 2, 2> gc(sys);
          auto b = GuaranteedCostBelief<4>::from_prior(s.prior.mean, s.prior.cov);
          std::vector<GuaranteedCostBelief<4>> posteriors;
          std::vector<double> nis;
          int rejected = 0;
          const auto start = std::chrono::steady_clock::now();
          for (int k = 0; k < data.steps; ++k) {
            rejected += gc.predict(b) != Status::Accepted;
            const UpdateReport<2> r = gc.update(b, data.runs[0].z[k]);
            rejected += r.status != Status::Accepted;
            nis.push_back(r.nis);
            posteriors.push_back(b);
          }
          const auto elapsed = std::chrono::steady_clock::now() - start;
          RunScorer scorer(data.steps, trace);
          for (int k = 0; k < data.steps; ++k)
            scorer.add((k + 1) * data.dt, data.runs[0].truth[k], posteriors[k].mean,
                       posteriors[k].covariance(), nis[k], data.runs[0].z[k]);
          return std::move(scorer).result(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed),
                                          rejected);
        }}}};
}

const std::vector<TrackingCase>& cases() {
  static const std::vector<TrackingCase> all = {constant_velocity(),    range_bearing(), outliers(),
                                                wrong_noise(),          data_loss(),     model_mismatch(),
                                                parameter_uncertainty()};
  return all;
}

const TrackingCase& find_case(const std::string& name) {
  for (const TrackingCase& c : cases())
    if (c.name == name) return c;
  throw std::invalid_argument("tracking: no case '" + name + "'");
}

}  // namespace

const std::vector<std::string>& tracking_case_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const TrackingCase& c : cases()) n.push_back(c.name);
    return n;
  }();
  return names;
}

bool tracking_case_has(const std::string& case_name, const std::string& estimator) {
  const TrackingCase& c = find_case(case_name);
  return std::any_of(c.estimators.begin(), c.estimators.end(),
                     [&](const auto& e) { return e.name == estimator; });
}

std::vector<EstimatorInfo> tracking_estimators() {
  std::vector<EstimatorInfo> out;
  for (const TrackingCase& c : cases())
    for (const TrackingEstimator& e : c.estimators) {
      if (std::any_of(out.begin(), out.end(), [&](const EstimatorInfo& x) { return x.name == e.name; }))
        continue;
      out.push_back(
          {e.name, e.family, [name = e.name](const ScenarioSpec& spec, std::uint64_t seed, bool trace) {
             for (const TrackingEstimator& x : find_case(spec.tracking_case).estimators)
               if (x.name == name) return x.run(seed, trace);
             throw std::invalid_argument("tracking: " + name + " does not run in case " + spec.tracking_case);
           }});
    }
  return out;
}

}  // namespace uavkf::app
