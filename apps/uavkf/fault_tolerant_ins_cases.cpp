#include "fault_tolerant_ins_cases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fdi_cases.hpp"
#include "flight_cases.hpp"
#include "uavkf/eval/rmse.hpp"

namespace uavkf::app {
namespace {

struct Row {
  const char* name;
  fdi::FaultResponse response;
};
constexpr Row kRows[] = {{"cusum-exclusion", fdi::FaultResponse::Exclude},
                         {"robust-adaptive", fdi::FaultResponse::ScaleNoise}};

// The channels the replay guards (those of the sources that read a stream) that have data.
int guarded_channels(const FlightLog& log) {
  return 2 * !log.gnss.empty() + !log.baro.empty() + !log.mag.empty() + !log.range.empty() +
         !log.flow.empty() + !log.uwb.empty();
}

RunOutput exclusion_run(const Row& row, const ScenarioSpec& spec, std::uint64_t seed) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  const double end_s = log.imu.back().t_s;
  const std::vector<SensorFaultWindow> faults = sensor_fault_windows(config, end_s);
  if (faults.empty())
    throw std::invalid_argument(spec.flight_source +
                                ": no sensor fault for the fault-tolerant INS rows to score");

  nav::InsReplayOptions options = ins_options(config);  // the Gated-Adaptive-EKF, as the tests watch
  options.fault_exclusion = fdi::AidExclusionOptions{
      .false_alarms_per_hour = kFdiDesignRate / std::max(1, guarded_channels(log)), .response = row.response};
  const auto start = std::chrono::steady_clock::now();
  const nav::InsReplayResult r = nav::replay_ins(log, options);
  const auto elapsed =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start);
  RunOutput out = fdi_ins_output(log, r, elapsed, faults.front().window);
  RunMetrics& m = out.metrics;

  // Each fault interval is one alarm (fdi_cases.hpp's scoring).
  std::vector<double> alarm_s;
  std::vector<std::string> alarm_channel;
  double faulty_s = 0.0;
  for (const nav::FaultInterval& e : r.fault_intervals) {
    alarm_s.push_back(e.start_s);
    alarm_channel.push_back(e.channel);
    faulty_s += (std::isnan(e.end_s) ? end_s : e.end_s) - e.start_s;
  }
  const double from_s = r.gnss_position_reset_s < 0.0 ? end_s : r.gnss_position_reset_s + kFdiAlignmentS;
  record_score(score_channel_alarms(alarm_s, alarm_channel, faults, from_s, first_fault_s(config, end_s)), m);
  m.extra["faulty_s"] = faulty_s;  // every channel's time excluded (or R-scaled), summed
  m.steps = static_cast<int>(log.imu.size());
  m.ns_per_step =
      static_cast<double>(elapsed.count()) / static_cast<double>(std::max<std::size_t>(1, log.imu.size()));
  for (const nav::InnovationStats& s : r.sensors) m.rejected += s.rejected;
  return out;
}

}  // namespace

std::vector<EstimatorInfo> fault_tolerant_ins_estimators() {
  std::vector<EstimatorInfo> out;
  for (const Row& row : kRows)
    out.push_back({row.name, eval::EstimatorFamily::RobustAdaptive,
                   [row](const ScenarioSpec& spec, std::uint64_t seed, bool) {
                     return exclusion_run(row, spec, seed);
                   }});
  return out;
}

bool is_fault_tolerant_ins_estimator(const std::string& name) {
  return std::any_of(std::begin(kRows), std::end(kRows), [&](const Row& r) { return name == r.name; });
}

RunOutput fdi_ins_output(const FlightLog& log, const nav::InsReplayResult& r,
                         std::chrono::nanoseconds elapsed, const FaultWindow& first_fault) {
  RunOutput out = score_ins_track(log, r.track, r.track_cov_pva, r.gnss_position_reset_s,
                                  r.find("gnss position"), elapsed, false);
  RunMetrics& m = out.metrics;
  m.extra = {{"position_rmse_m", m.rmse}};
  m.rmse = NAN;
  m.nees = m.nees_inside = m.nis = NAN;
  const std::vector<nav::InsTrackPoint>& track = r.track;
  const double fault_start_s = first_fault.start_s, fault_end_s = first_fault.end_s;
  eval::Rmse during, after;
  const double datum = log.truth.empty() ? 0.0 : log.truth.front().p_n.z();
  TimeCursor cursor(track);  // the estimate at or before each truth time, as score_ins_track
  for (const TruthSample& t : log.truth) {
    const std::optional<std::size_t> k = cursor.at(t.t_s);
    if (t.t_s < fault_start_s || !k) continue;
    Vec<3> e = t.p_n - track[*k].p_n;
    e.z() -= datum;
    (t.t_s < fault_end_s ? during : after).add(e);
  }
  m.extra["position_rmse_fault_m"] = during.count() ? during.value() : NAN;
  m.extra["position_rmse_after_m"] = after.count() ? after.value() : NAN;
  return out;
}

}  // namespace uavkf::app
