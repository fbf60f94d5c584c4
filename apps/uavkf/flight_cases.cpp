#include "flight_cases.hpp"

#include <chrono>
#include <cmath>
#include <numbers>

#include "attitude_estimators.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/core/chi_square.hpp"
#include "uavkf/core/so3.hpp"
#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::app {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr int kTraceEvery = 10;  // truth samples per trace point (10 Hz at the default 100 Hz)

FlightLog fly(const ScenarioSpec& spec, std::uint64_t seed, sim::SimulationConfig* used = nullptr) {
  sim::SimulationConfig c = scenario::parse_scenario(spec.flight_text, spec.flight_source).config;
  c.seed = seed;
  if (spec.duration_s) c.duration_s = *spec.duration_s;
  if (used) *used = c;
  FlightLog log = sim::simulate(c);
  if (log.imu.size() < 2 || log.truth.empty())
    throw std::invalid_argument(spec.flight_source + ": the flight is too short to estimate anything");
  return log;
}

// Mean NEES and the fraction inside the per-step 95% interval of chi2(dof). A step whose
// covariance is not positive definite (NEES not finite) counts as outside and as a failure.
class NeesScore {
 public:
  explicit NeesScore(int dof) : lower_(chi_square_quantile(0.025, dof)), upper_(chi_square_quantile(0.975, dof)) {}
  void add(double nees) {
    ++n_;
    if (!std::isfinite(nees)) {
      ++failures_;
      return;
    }
    sum_ += nees;
    inside_ += nees >= lower_ && nees <= upper_;
  }
  void write(RunMetrics& m) const {
    if (n_ == 0) return;
    m.nees = n_ > failures_ ? sum_ / (n_ - failures_) : NAN;
    m.nees_inside = inside_ / n_;
    m.covariance_failures = failures_;
  }

 private:
  double lower_, upper_, sum_ = 0.0, inside_ = 0.0;
  int n_ = 0, failures_ = 0;
};

template <int N> double nees_of(const Vec<N>& e, const Mat<N, N>& P) {
  Eigen::LLT<Mat<N, N>> llt;
  if (!all_finite(P) || !factor_llt(P, llt)) return NAN;
  return e.dot(llt.solve(e));
}

// Walks time-stamped samples (IMU samples, INS track points) along the truth: the index of the
// last one at or before each truth sample.
template <class Sample> class TimeCursor {
 public:
  explicit TimeCursor(const std::vector<Sample>& samples) : samples_(samples) {}
  std::optional<std::size_t> at(double t_s) {
    while (next_ < samples_.size() && samples_[next_].t_s <= t_s + 1e-9) ++next_;
    if (next_ == 0) return std::nullopt;
    return next_ - 1;
  }

 private:
  const std::vector<Sample>& samples_;
  std::size_t next_ = 0;
};

Vec<3> euler_deg(const Eigen::Quaterniond& q) {
  const Mat<3, 3> R = q.toRotationMatrix();  // ZYX: yaw, pitch, roll
  return kDeg * Vec<3>(std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)),
                       std::atan2(R(1, 0), R(0, 0)));
}

Trace empty_trace(std::vector<std::string> components) {
  Trace t;
  const std::size_t n = components.size();
  t.components = std::move(components);
  t.truth.resize(n);
  t.estimate.resize(n);
  t.sigma.resize(n);
  return t;
}

// The attitude estimators report relative to magnetic north (no declination is given them),
// so their attitude is compared with the truth turned by the simulated declination.
RunOutput attitude_run(const AttitudeEstimator& estimator, const ScenarioSpec& spec, std::uint64_t seed,
                       bool with_trace) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  const auto start = std::chrono::steady_clock::now();
  const AttitudeTrack track = estimator.run(log, true);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  const Eigen::Quaterniond to_magnetic(Eigen::AngleAxisd(-config.mag.declination_rad, Vec<3>::UnitZ()));

  RunOutput out;
  std::optional<Trace> trace;
  if (with_trace) trace = empty_trace({"roll (deg)", "pitch (deg)", "yaw (deg)"});
  NeesScore nees(3);
  double sq = 0.0, sq_heading = 0.0;
  int n = 0;
  TimeCursor cursor(log.imu);  // the track has one attitude per IMU sample
  for (std::size_t i = 0; i < log.truth.size(); ++i) {
    const auto k = cursor.at(log.truth[i].t_s);
    if (!k) continue;
    const Eigen::Quaterniond q_true = to_magnetic * log.truth[i].q_nb;
    const Eigen::Quaterniond& q_est = track.q_nb[*k];
    const Vec<3> e = boxminus(q_true, q_est);  // q_true = q_est ⊞ e, the filters' error convention
    sq += e.squaredNorm();
    sq_heading += std::pow(eval::attitude_error(q_est, q_true).heading_rad, 2);
    ++n;
    const double nees_k = track.cov.empty() ? NAN : nees_of<3>(e, track.cov[*k]);
    if (!track.cov.empty()) nees.add(nees_k);  // a complementary filter has no covariance
    if (trace && i % kTraceEvery == 0) {
      const Vec<3> truth = euler_deg(q_true), est = euler_deg(q_est);
      trace->t_s.push_back(log.truth[i].t_s);
      for (int c = 0; c < 3; ++c) {
        trace->truth[c].push_back(truth(c));
        trace->estimate[c].push_back(est(c));
        trace->sigma[c].push_back(track.cov.empty() ? NAN : kDeg * std::sqrt(track.cov[*k](c, c)));
      }
      trace->nees.push_back(nees_k);
      trace->nis.push_back(NAN);
    }
  }
  if (n > 0) {
    out.metrics.rmse = kDeg * std::sqrt(sq / n);
    out.metrics.extra["heading_rmse_deg"] = kDeg * std::sqrt(sq_heading / n);
  }
  nees.write(out.metrics);
  out.metrics.steps = static_cast<int>(log.imu.size());
  out.metrics.ns_per_step =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed).count()) / log.imu.size();
  out.trace = std::move(trace);
  return out;
}

struct InsVariant {
  std::string name, family;
  void (*configure)(nav::InsReplayOptions&);
};

// The variants differ in one thing each: the gates (robustness to outliers), the receiver
// accuracy adaptation (unknown noise), the optional states.
const std::vector<InsVariant>& ins_variants() {
  static const std::vector<InsVariant> v = {
      {"EKF", "EKF",
       [](nav::InsReplayOptions& o) {
         o.aids.for_each([](auto& a) { nav::set_policy(a, Standard{}); });  // every row ungated
         o.aids.get<nav::GnssAid>().params.accuracy_adaptive = false;
       }},
      {"Gated-EKF", "robust", [](nav::InsReplayOptions& o) { o.aids.get<nav::GnssAid>().params.accuracy_adaptive = false; }},
      {"Gated-Adaptive-EKF", "robust adaptive", [](nav::InsReplayOptions&) {}},
      {"EKF-24", "robust adaptive", [](nav::InsReplayOptions& o) { o.mag_wind_states = true; }},
  };
  return v;
}

RunOutput ins_run(const InsVariant& variant, const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  nav::InsReplayOptions options;
  options.ins.declination_rad = config.mag.declination_rad;  // known, as PX4 knows it from its tables
  options.aids.get<nav::DragAid>().params.drag_per_s =
      sim::QuadrotorDynamics(config.vehicle).momentum_drag_per_s();  // as EKF2_MCOEF is tuned
  options.track_covariance = true;
  variant.configure(options);
  const auto start = std::chrono::steady_clock::now();
  const nav::InsReplayResult r = nav::replay_ins(log, options);
  const auto elapsed = std::chrono::steady_clock::now() - start;

  RunOutput out;
  std::optional<Trace> trace;
  if (with_trace) trace = empty_trace({"north (m)", "east (m)", "down (m)"});
  NeesScore nees(9);
  double sq_p = 0.0, sq_v = 0.0, sq_att = 0.0;
  int n = 0;
  TimeCursor cursor(r.track);
  // Scored from 1 s after the first GNSS fix: before it the INS has no position. Its heights
  // are above where the replay began (the barometer's first reading is taken as its bias), so
  // the truth's down axis is counted from its start too.
  const double from_s = r.first_gnss_fix_s < 0.0 ? INFINITY : r.first_gnss_fix_s + 1.0;
  const Vec<3> datum(0.0, 0.0, log.truth.empty() ? 0.0 : log.truth.front().p_n.z());
  for (std::size_t i = 0; i < log.truth.size(); ++i) {
    const TruthSample& truth = log.truth[i];
    const auto k = cursor.at(truth.t_s);
    if (!k || truth.t_s < from_s) continue;
    const nav::InsTrackPoint& p = r.track[*k];
    Vec<9> e;
    const Vec<3> p_true = truth.p_n - datum;
    e << p_true - p.p_n, truth.v_n - p.v_n, boxminus(truth.q_nb, p.q_nb);
    sq_p += e.head<3>().squaredNorm();
    sq_v += e.segment<3>(3).squaredNorm();
    sq_att += e.tail<3>().squaredNorm();
    ++n;
    const double nees_k = nees_of<9>(e, p.cov_pva);
    nees.add(nees_k);
    if (trace && i % kTraceEvery == 0) {
      trace->t_s.push_back(truth.t_s);
      for (int c = 0; c < 3; ++c) {
        trace->truth[c].push_back(p_true(c));
        trace->estimate[c].push_back(p.p_n(c));
        trace->sigma[c].push_back(std::sqrt(p.cov_pva(c, c)));
      }
      trace->nees.push_back(nees_k);
      trace->nis.push_back(NAN);
    }
  }
  if (n > 0) {
    out.metrics.rmse = std::sqrt(sq_p / n);
    out.metrics.extra["velocity_rmse_mps"] = std::sqrt(sq_v / n);
    out.metrics.extra["attitude_rmse_deg"] = kDeg * std::sqrt(sq_att / n);
  }
  nees.write(out.metrics);
  if (const nav::InnovationStats* g = r.find("gnss position"); g && !g->normalised_sq.empty()) {
    double s = 0.0;
    for (double x : g->normalised_sq) s += x;
    out.metrics.nis = s / static_cast<double>(g->normalised_sq.size());
  }
  for (const nav::InnovationStats& s : r.sensors) out.metrics.rejected += s.rejected;
  out.metrics.steps = static_cast<int>(log.imu.size());
  out.metrics.ns_per_step =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed).count()) / log.imu.size();
  out.trace = std::move(trace);
  return out;
}

}  // namespace

std::vector<EstimatorInfo> attitude_flight_estimators() {
  std::vector<EstimatorInfo> out;
  for (const AttitudeEstimator& e : attitude_estimators())
    out.push_back({e.name, e.family, [&e](const ScenarioSpec& spec, std::uint64_t seed, bool trace) {
                     return attitude_run(e, spec, seed, trace);
                   }});
  return out;
}

std::vector<EstimatorInfo> ins_flight_estimators() {
  std::vector<EstimatorInfo> out;
  for (const InsVariant& v : ins_variants())
    out.push_back({v.name, v.family, [&v](const ScenarioSpec& spec, std::uint64_t seed, bool trace) {
                     return ins_run(v, spec, seed, trace);
                   }});
  return out;
}

}  // namespace uavkf::app
