#include "flight_cases.hpp"

#include <chrono>
#include <cmath>
#include <numbers>

#include "attitude_estimators.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/core/so3.hpp"
#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/eval/nees.hpp"
#include "uavkf/eval/rmse.hpp"
#include "uavkf/eval/run_consistency.hpp"
#include "uavkf/nav/altitude_kf.hpp"
#include "uavkf/nav/heading_alignment.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::app {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr int kTraceEvery = 10;  // truth samples per trace point (10 Hz at the default 100 Hz)

}  // namespace

scenario::Scenario flight_scenario(const ScenarioSpec& spec, std::uint64_t seed) {
  scenario::Scenario s = scenario::parse_scenario(spec.flight_text, spec.flight_source);
  s.config.seed = seed;
  if (spec.duration_s) s.config.duration_s = *spec.duration_s;
  return s;
}

FlightLog fly(const ScenarioSpec& spec, std::uint64_t seed, sim::SimulationConfig* used) {
  const scenario::Scenario s = flight_scenario(spec, seed);
  const sim::SimulationConfig& c = s.config;
  if (used) *used = c;
  FlightLog log = s.control ? control::fly_closed_loop(c, *s.control).log : sim::simulate(c);
  if (log.imu.size() < 2 || log.truth.empty())
    throw std::invalid_argument(spec.flight_source + ": the flight is too short to estimate anything");
  return log;
}

namespace {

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
  eval::RunConsistency consistency(3);
  eval::Rmse attitude, heading;
  TimeCursor cursor(log.imu);  // the track has one attitude per IMU sample
  for (std::size_t i = 0; i < log.truth.size(); ++i) {
    const auto k = cursor.at(log.truth[i].t_s);
    if (!k) continue;
    const Eigen::Quaterniond q_true = to_magnetic * log.truth[i].q_nb;
    const Eigen::Quaterniond& q_est = track.q_nb[*k];
    const Vec<3> e = boxminus(q_true, q_est);  // q_true = q_est ⊞ e, the filters' error convention
    attitude.add(e);
    heading.add(eval::attitude_error(q_est, q_true).heading_rad);
    const double nees_k = track.cov.empty() ? NAN : eval::nees(e, track.cov[*k]);
    if (!track.cov.empty()) consistency.add_nees(nees_k);  // a complementary filter has no covariance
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
  if (attitude.count() > 0) {
    out.metrics.rmse = kDeg * attitude.value();
    out.metrics.extra["heading_rmse_deg"] = kDeg * heading.value();
  }
  record_consistency(consistency, out.metrics);
  out.metrics.steps = static_cast<int>(log.imu.size());
  out.metrics.ns_per_step =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed).count()) /
      log.imu.size();
  out.trace = std::move(trace);
  return out;
}

struct InsVariant {
  std::string name;
  eval::EstimatorFamily family;
  void (*configure)(nav::InsReplayOptions&);
};

// The variants differ in one thing each: the gates (robustness to outliers), the receiver
// accuracy adaptation (unknown noise), the optional states, the RTS smoother over the
// whole flight (nav/ins_smoother.hpp: not causal, every estimate uses every measurement).
const std::vector<InsVariant>& ins_variants() {
  static const std::vector<InsVariant> v = {
      {"EKF", eval::EstimatorFamily::Ekf,
       [](nav::InsReplayOptions& o) {
         o.aids.for_each([](auto& a) { nav::set_policy(a, Standard{}); });  // every row ungated
         o.aids.get<nav::GnssAid>().params.accuracy_adaptive = false;
       }},
      {"Gated-EKF", eval::EstimatorFamily::Robust,
       [](nav::InsReplayOptions& o) { o.aids.get<nav::GnssAid>().params.accuracy_adaptive = false; }},
      {"Gated-Adaptive-EKF", eval::EstimatorFamily::RobustAdaptive, [](nav::InsReplayOptions&) {}},
      {"EKF-24", eval::EstimatorFamily::RobustAdaptive,
       [](nav::InsReplayOptions& o) { o.mag_wind_states = true; }},
      {"RTS-Gated-Adaptive-EKF", eval::EstimatorFamily::Smoother,
       [](nav::InsReplayOptions& o) { o.smooth = true; }},
  };
  return v;
}

}  // namespace

RunOutput score_ins_track(const FlightLog& log, const std::vector<nav::InsTrackPoint>& track,
                          const std::vector<Mat<9, 9>>& cov_pva, double first_gnss_fix_s,
                          const nav::InnovationStats* gnss, std::chrono::nanoseconds elapsed,
                          bool with_trace) {
  RunOutput out;
  std::optional<Trace> trace;
  if (with_trace) trace = empty_trace({"north (m)", "east (m)", "down (m)"});
  eval::RunConsistency consistency(9);
  eval::Rmse position, velocity, attitude;
  TimeCursor cursor(track);
  // Scored from 1 s after the first GNSS fix: before it the INS has no position. Its heights
  // are above where the replay began (the barometer's first reading is taken as its bias), so
  // the truth's down axis is counted from its start too.
  const double from_s = first_gnss_fix_s < 0.0 ? INFINITY : first_gnss_fix_s + 1.0;
  const Vec<3> datum(0.0, 0.0, log.truth.empty() ? 0.0 : log.truth.front().p_n.z());
  for (std::size_t i = 0; i < log.truth.size(); ++i) {
    const TruthSample& truth = log.truth[i];
    const auto k = cursor.at(truth.t_s);
    if (!k || truth.t_s < from_s) continue;
    const nav::InsTrackPoint& p = track[*k];
    const Mat<9, 9> P = cov_pva.empty() ? Mat<9, 9>::Constant(NAN) : cov_pva.at(*k);
    Vec<9> e;
    const Vec<3> p_true = truth.p_n - datum;
    e << p_true - p.p_n, truth.v_n - p.v_n, boxminus(truth.q_nb, p.q_nb);
    position.add(e.head<3>());
    velocity.add(e.segment<3>(3));
    attitude.add(e.tail<3>());
    const double nees_k = eval::nees(e, P);
    consistency.add_nees(nees_k);
    if (trace && i % kTraceEvery == 0) {
      trace->t_s.push_back(truth.t_s);
      for (int c = 0; c < 3; ++c) {
        trace->truth[c].push_back(p_true(c));
        trace->estimate[c].push_back(p.p_n(c));
        trace->sigma[c].push_back(std::sqrt(P(c, c)));
      }
      trace->nees.push_back(nees_k);
      trace->nis.push_back(NAN);
    }
  }
  if (position.count() > 0) {
    out.metrics.rmse = position.value();
    out.metrics.extra["velocity_rmse_mps"] = velocity.value();
    out.metrics.extra["attitude_rmse_deg"] = kDeg * attitude.value();
  }
  if (gnss)
    for (double nis : gnss->normalised_sq) consistency.add_nis(nis);
  record_consistency(consistency, out.metrics);
  out.metrics.steps = static_cast<int>(log.imu.size());
  out.metrics.ns_per_step = static_cast<double>(elapsed.count()) / log.imu.size();
  out.trace = std::move(trace);
  return out;
}

nav::InsReplayOptions ins_options(const sim::SimulationConfig& config) {
  nav::InsReplayOptions options;
  options.ins.declination_rad = config.mag.declination_rad;  // known, as PX4 knows it from its tables
  options.aids.get<nav::DragAid>().params.drag_per_s =
      sim::QuadrotorDynamics(config.vehicle).momentum_drag_per_s();  // as EKF2_MCOEF is tuned
  options.track_covariance = true;
  return options;
}

namespace {

RunOutput ins_run(const InsVariant& variant, const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  nav::InsReplayOptions options = ins_options(config);
  variant.configure(options);
  const auto start = std::chrono::steady_clock::now();
  const nav::InsReplayResult r = nav::replay_ins(log, options);
  const auto elapsed =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start);
  RunOutput out = score_ins_track(log, options.smooth ? r.smoothed_track : r.track,
                                  options.smooth ? r.smoothed_cov_pva : r.track_cov_pva,
                                  r.gnss_position_reset_s, r.find("gnss position"), elapsed, with_trace);
  for (const nav::InnovationStats& s : r.sensors) out.metrics.rejected += s.rejected;
  return out;
}

// The in-flight heading alignment bank (nav/heading_alignment.hpp): six InsEkf hypotheses
// from an unknown heading — no magnetometer — fusing GNSS and the barometer, started as the
// replay starts (levelled on the first IMU sample, the origin with a 1 km σ, the barometer's
// first reading its bias); the track is the best hypothesis's at each IMU sample.
RunOutput heading_alignment_run(const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  const nav::InsReplayOptions options = ins_options(config);
  const auto start = std::chrono::steady_clock::now();
  nav::HeadingAlignment<nav::InsEkf> bank(options.ins, options.aids);
  const ImuSample& imu0 = log.imu.front();
  const std::optional<Eigen::Quaterniond> level =
      nav::attitude_from_accel_mag(Vec<3>(imu0.delta_velocity_mps / imu0.dt_s), nullptr, 0.0);
  const double baro0 = log.baro.empty() ? 0.0 : log.baro.front().altitude_m;
  if (!level || bank.initialise(*level, Vec<3>::Zero(), 1000.0, baro0) != Status::Accepted)
    throw std::invalid_argument(spec.flight_source + ": the first IMU sample cannot level the filter");
  std::vector<nav::InsTrackPoint> track;
  std::vector<Mat<9, 9>> cov_pva;
  track.reserve(log.imu.size());
  cov_pva.reserve(log.imu.size());
  double first_fix_s = -1.0;
  std::size_t g = 0, b = 0;
  for (std::size_t k = 1; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    if (bank.predict(s) != Status::Accepted) continue;
    for (; g < log.gnss.size() && log.gnss[g].t_s <= s.t_s + 1e-9; ++g) {
      (void)bank.fuse(log.gnss[g]);
      if (first_fix_s < 0.0) first_fix_s = log.gnss[g].t_s;
    }
    for (; b < log.baro.size() && log.baro[b].t_s <= s.t_s + 1e-9; ++b) bank.fuse(log.baro[b]);
    const nav::InsEkf::Belief& x = bank.best().belief();
    track.push_back({s.t_s, x.mean.get<nav::kPos>(), x.mean.get<nav::kVel>(), x.mean.get<nav::kAtt>()});
    cov_pva.push_back(x.cov.topLeftCorner<9, 9>());
  }
  const auto elapsed =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start);
  return score_ins_track(log, track, cov_pva, first_fix_s, nullptr, elapsed, with_trace);
}

// The altitude KF (nav/altitude_kf.hpp) on the range finder, with or without the barometer,
// its attitude from the MEKF AHRS run over the same log (as a flight controller would give
// it); scored against the truth's height above the simulator's ground plane (z_n = 0), its
// NEES over height and climb rate, its NIS over the range rows.
RunOutput altitude_run(bool with_baro, const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  const FlightLog log = fly(spec, seed);
  const AttitudeTrack attitude = attitude_estimators().front().run(log, true);  // mekf
  const auto start = std::chrono::steady_clock::now();
  nav::RangeAltitudeKf kf({}, log.range.empty() ? 0.0 : log.range.front().range_m);
  std::vector<nav::RangeAltitudeKf::Belief> track;
  track.reserve(log.imu.size());
  eval::RunConsistency consistency(2);
  int rejected = 0;
  std::size_t r = 0, b = 0;
  for (std::size_t k = 0; k < log.imu.size(); ++k) {
    const ImuSample& s = log.imu[k];
    const Eigen::Quaterniond& q = attitude.q_nb[k];
    if (k > 0) rejected += kf.predict(s, q) != Status::Accepted;
    for (; r < log.range.size() && log.range[r].t_s <= s.t_s + 1e-9; ++r) {
      const nav::HeightFusion f = kf.fuse_range(log.range[r], q);
      rejected += f.status == Status::GatedOut;
      if (f.status == Status::Accepted || f.status == Status::GatedOut) {
        consistency.add_nis(f.report.nis);
      }
    }
    if (with_baro)
      for (; b < log.baro.size() && log.baro[b].t_s <= s.t_s + 1e-9; ++b)
        rejected += kf.fuse_baro(log.baro[b].altitude_m).status == Status::GatedOut;
    track.push_back(kf.belief());
  }
  const auto elapsed = std::chrono::steady_clock::now() - start;

  RunOutput out;
  std::optional<Trace> trace;
  if (with_trace) trace = empty_trace({"height (m)"});
  eval::Rmse height;
  TimeCursor cursor(log.imu);
  for (std::size_t i = 0; i < log.truth.size(); ++i) {
    const auto k = cursor.at(log.truth[i].t_s);
    if (!k) continue;
    const nav::RangeAltitudeKf::Belief& x = track[*k];
    const Vec<2> e(-log.truth[i].p_n.z() - x.mean(0), -log.truth[i].v_n.z() - x.mean(1));
    height.add(e.head<1>());
    const double nees_k = eval::nees(e, Mat<2, 2>(x.cov.topLeftCorner<2, 2>()));
    consistency.add_nees(nees_k);
    if (trace && i % kTraceEvery == 0) {
      trace->t_s.push_back(log.truth[i].t_s);
      trace->truth[0].push_back(-log.truth[i].p_n.z());
      trace->estimate[0].push_back(x.mean(0));
      trace->sigma[0].push_back(std::sqrt(x.cov(0, 0)));
      trace->nees.push_back(nees_k);
      trace->nis.push_back(NAN);
    }
  }
  if (height.count() > 0) out.metrics.rmse = height.value();
  record_consistency(consistency, out.metrics);
  out.metrics.rejected = rejected;
  out.metrics.steps = static_cast<int>(log.imu.size());
  out.metrics.ns_per_step =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(elapsed).count()) /
      log.imu.size();
  out.trace = std::move(trace);
  return out;
}

}  // namespace

std::vector<EstimatorInfo> altitude_flight_estimators() {
  return {{"AltitudeKF", eval::EstimatorFamily::Kf,
           [](const ScenarioSpec& spec, std::uint64_t seed, bool trace) {
             return altitude_run(false, spec, seed, trace);
           }},
          {"AltitudeKF-baro", eval::EstimatorFamily::Kf,
           [](const ScenarioSpec& spec, std::uint64_t seed, bool trace) {
             return altitude_run(true, spec, seed, trace);
           }}};
}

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
  out.push_back({"HeadingAlignment-EKF", eval::EstimatorFamily::MultipleModel, heading_alignment_run});
  return out;
}

}  // namespace uavkf::app
