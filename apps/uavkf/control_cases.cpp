#include "control_cases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "fdi_cases.hpp"
#include "flight_cases.hpp"
#include "rotor_fault_cases.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/control/closed_loop_run.hpp"

namespace uavkf::app {
namespace {

constexpr double kTraceEveryS = 0.05;  // 20 Hz is enough for a plot

struct ControlRow {
  control::ControlLaw law;
  control::FeedbackSource feedback;
  bool wind_feed_forward = false;
  bool fault_tolerant = false;
};

std::string row_name(const ControlRow& r) {
  return control::to_string(r.law) + " (" + control::to_string(r.feedback) + ")" +
         (r.wind_feed_forward ? " + wind feed-forward" : "") + (r.fault_tolerant ? " + fault-tolerant" : "");
}

// Every law on every feedback; each law with the feed-forward, then with fault tolerance, on
// the truth (what the addition buys a perfect state) and on the EKF.
const std::vector<ControlRow>& control_rows() {
  static const std::vector<ControlRow> rows = [] {
    std::vector<ControlRow> out;
    for (const control::ControlLaw law : scenario::kControlLaws)
      for (const control::FeedbackSource feedback : scenario::kFeedbackSources)
        out.push_back({law, feedback});
    for (const bool feed_forward : {true, false})
      for (const control::ControlLaw law : scenario::kControlLaws)
        for (const control::FeedbackSource feedback :
             {control::FeedbackSource::Truth, control::FeedbackSource::InsEkf})
          out.push_back({law, feedback, feed_forward, !feed_forward});
    return out;
  }();
  return rows;
}

// The feedback's: the truth, the UKF, else an EKF (the INS EKF, a Kalman AHRS).
eval::EstimatorFamily family_of(control::FeedbackSource feedback) {
  if (feedback == control::FeedbackSource::Truth) return eval::EstimatorFamily::Truth;
  if (feedback == control::FeedbackSource::InsUkf) return eval::EstimatorFamily::Ukf;
  return eval::EstimatorFamily::Ekf;
}

// The flight's first actuator fault (the earliest to start), its window ending at the
// flight's end at most.
std::optional<FaultWindow> first_actuator_fault(const sim::SimulationConfig& c) {
  std::optional<FaultWindow> first;
  for (const sim::ActuatorFault& f : c.actuator_faults)
    if (f.start_s < c.duration_s && (!first || f.start_s < first->start_s))
      first = FaultWindow{f.start_s, std::min(f.end_s, c.duration_s)};
  return first;
}

Trace control_trace(const control::ClosedLoopRun& run) {
  Trace t;
  t.components = {"north (m)", "east (m)", "down (m)"};
  for (auto* v : {&t.truth, &t.estimate, &t.sigma, &t.reference}) v->resize(3);
  double next = -INFINITY;
  for (std::size_t i = 0; i < run.record.size() && i < run.log.truth.size(); ++i) {
    const sim::ControlSample& r = run.record[i];
    if (r.t_s < next) continue;
    next = r.t_s + kTraceEveryS - 1e-9;
    t.t_s.push_back(r.t_s);
    for (int c = 0; c < 3; ++c) {
      t.truth[c].push_back(run.log.truth[i].p_n(c));
      t.estimate[c].push_back(r.fed_p_n(c));
      t.sigma[c].push_back(NAN);
      t.reference[c].push_back(r.reference.p_n(c));
    }
    t.nees.push_back(NAN);
    t.nis.push_back(NAN);
  }
  return t;
}

RunOutput control_run(const ControlRow& row, const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  const scenario::Scenario s = flight_scenario(spec, seed);
  const sim::SimulationConfig& c = s.config;
  control::ClosedLoopOptions o = s.control.value_or(scenario::closed_loop_defaults(c));
  o.law = row.law;
  o.feedback = row.feedback;
  o.wind_feed_forward = row.wind_feed_forward;
  o.fault_tolerant = row.fault_tolerant;
  if (!(o.score_from_s < c.duration_s))
    throw std::invalid_argument(spec.flight_source +
                                ": the flight ends before its scoring starts (score_from_s)");
  const std::optional<FaultWindow> fault = first_actuator_fault(c);
  if (row.fault_tolerant &&
      !std::any_of(c.actuator_faults.begin(), c.actuator_faults.end(), scored_rotor_fault))
    throw std::invalid_argument(spec.flight_source +
                                ": no actuator fault (a fault-tolerant row needs an [[actuator_faults]])");

  RunOutput out;
  RunMetrics& m = out.metrics;
  const auto start = std::chrono::steady_clock::now();
  std::optional<control::ClosedLoopRun> flown;
  try {
    flown = control::fly_closed_loop(c, o);
  } catch (const sim::FlightDiverged&) {
    // A flight whose state went non-finite is the row's result, not the campaign's end (an
    // empty trace, so a resumed campaign does not fly it again).
    m.extra["diverged"] = 1.0;
    if (with_trace) out.trace.emplace().components = {"north (m)", "east (m)", "down (m)"};
    return out;
  }
  const double ns =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
  const control::ClosedLoopRun& run = *flown;
  const control::ClosedLoopMetrics& k = run.metrics;
  m.rmse = k.tracking_rmse_m;
  m.steps = k.scored_samples;
  m.ns_per_step = ns / std::max(1.0, std::round(c.duration_s * c.physics_rate_hz));
  m.extra["diverged"] = 0.0;
  m.extra["tracking_rmse_m"] = k.tracking_rmse_m;
  m.extra["peak_error_m"] = k.peak_error_m;
  m.extra["control_effort_radps"] = k.control_effort_radps;
  m.extra["command_variation_radps"] = k.command_variation_radps;
  m.extra["estimate_rmse_m"] = k.estimate_rmse_m;
  m.extra["estimate_velocity_rmse_mps"] = k.estimate_velocity_rmse_mps;
  m.extra["estimate_attitude_rmse_deg"] = k.estimate_attitude_rmse_deg;
  if (o.wind_feed_forward) m.extra["wind_rmse_mps"] = k.wind_rmse_mps;
  if (o.fault_tolerant) m.extra["reallocated_at_s"] = k.reallocated_at_s;
  if (fault) {
    m.extra["tracking_rmse_before_m"] = control::tracking_error(run, o.score_from_s, fault->start_s).rmse_m;
    m.extra["tracking_rmse_during_m"] =
        control::tracking_error(run, std::max(o.score_from_s, fault->start_s), fault->end_s).rmse_m;
    m.extra["tracking_rmse_after_m"] =
        control::tracking_error(run, std::max(o.score_from_s, fault->end_s), INFINITY).rmse_m;
  }
  if (with_trace) out.trace = control_trace(run);
  return out;
}

bool windy(const sim::WindParams& w) {
  return !w.mean_n_mps.isZero() || w.turbulence.wind_speed_20ft_mps > 0.0 || !w.gusts.empty();
}

}  // namespace

std::vector<EstimatorInfo> control_estimators() {
  std::vector<EstimatorInfo> out;
  for (const ControlRow& row : control_rows())
    out.push_back({row_name(row), family_of(row.feedback),
                   [row](const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
                     return control_run(row, spec, seed, with_trace);
                   }});
  return out;
}

bool control_row_applies(const sim::SimulationConfig& flight, const std::string& name) {
  const auto& rows = control_rows();
  const auto row =
      std::find_if(rows.begin(), rows.end(), [&](const ControlRow& r) { return row_name(r) == name; });
  if (row == rows.end()) return false;
  if (row->fault_tolerant)
    return std::any_of(flight.actuator_faults.begin(), flight.actuator_faults.end(), scored_rotor_fault);
  if (row->wind_feed_forward) return windy(flight.wind);
  return true;
}

const std::set<std::string>& control_mean_extras() {
  static const std::set<std::string> keys = {"peak_error_m", "reallocated_at_s", "diverged"};
  return keys;
}

const std::vector<std::pair<std::string, std::string>>& control_table_extras() {
  static const std::vector<std::pair<std::string, std::string>> columns = {
      {"peak_error_m", "peak (m)"},
      {"control_effort_radps", "effort (rad/s)"},
      {"command_variation_radps", "Δcmd (rad/s)"},
      {"estimate_rmse_m", "estimate (m)"},
      {"estimate_attitude_rmse_deg", "attitude (deg)"},
      {"wind_rmse_mps", "wind (m/s)"},
      {"reallocated_at_s", "re-allocated (s)"},
      {"tracking_rmse_before_m", "before fault (m)"},
      {"tracking_rmse_during_m", "during (m)"},
      {"tracking_rmse_after_m", "after (m)"},
      {"diverged", "diverged"}};
  return columns;
}

}  // namespace uavkf::app
