#include "fdi_cases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "fault_tolerant_ins_cases.hpp"
#include "flight_cases.hpp"
#include "ins_residual_tests.hpp"
#include "redundant_imu_cases.hpp"
#include "rotor_fault_cases.hpp"

namespace uavkf::app {
namespace {

constexpr double kRocRates[] = {0.1, 1.0, 10.0, 100.0, 1000.0};

// The INS channels a sensor's faults show in.
std::vector<std::string> channels_of(sim::SensorChannel c) {
  switch (c) {
    case sim::SensorChannel::Gnss:
      return {"gnss position", "gnss velocity"};
    case sim::SensorChannel::Baro:
      return {"baro"};
    case sim::SensorChannel::Mag:
      return {"mag", "mag field"};
    case sim::SensorChannel::Range:
      return {"range"};
    case sim::SensorChannel::Flow:
      return {"flow"};
    case sim::SensorChannel::Uwb:
      return {"uwb"};
    case sim::SensorChannel::Gyro:
    case sim::SensorChannel::Accel:
      break;
  }
  return {};
}

RunOutput fdi_run(fdi::ResidualTest test, const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
  sim::SimulationConfig config;
  const FlightLog log = fly(spec, seed, &config);
  const double end_s = log.imu.back().t_s;
  const std::vector<SensorFaultWindow> faults = sensor_fault_windows(config, end_s);
  if (faults.empty())
    throw std::invalid_argument(
        spec.flight_source +
        ": no sensor fault a residual shows (an fdi scenario needs a bias step, drift, "
        "stuck, noise increase or spikes on an aiding sensor)");
  const double fault_free_until_s = first_fault_s(config, end_s);
  nav::InsReplayOptions options = ins_options(config);  // the Gated-Adaptive-EKF
  options.record_innovations = true;
  const auto start = std::chrono::steady_clock::now();
  const nav::InsReplayResult r = nav::replay_ins(log, options);
  const auto elapsed =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start);
  RunOutput out = fdi_ins_output(log, r, elapsed, faults.front().window);
  RunMetrics& m = out.metrics;
  const double from_s = r.gnss_position_reset_s < 0.0 ? end_s : r.gnss_position_reset_s + kFdiAlignmentS;
  std::size_t updates = 0, channels = 0;
  for (const nav::InnovationStats& s : r.sensors) {
    updates += s.series.size();
    channels += s.series.size() >= 2;
  }
  for (const double rate : kRocRates) {
    const std::string key = fmt::format("{:g}", rate);
    m.extra["roc_design_" + key] = rate;
    // The flight's rate shared by its channels: each test at rate/K per channel alarms at the
    // rate per flight hour over all K.
    fdi::ResidualTestOptions o;
    o.tests = {test};
    o.false_alarms_per_hour = rate / static_cast<double>(std::max<std::size_t>(1, channels));
    std::optional<InsResidualTests> tests;
    try {
      tests.emplace(r, o);  // the thresholds, set up per design rate: not timed
    } catch (const std::invalid_argument&) {
      // A rate no test can be set for on a slow channel (above one per sample, or a windowed
      // block beyond one per block): no ROC point there.
      m.extra["roc_detection_" + key] = m.extra["roc_false_alarms_" + key] = NAN;
      if (rate == kFdiDesignRate) throw;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    tests->run();
    const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    const fdi::ResidualMonitor& monitor = tests->monitor();
    std::vector<double> alarm_s;
    std::vector<std::string> alarm_channel;
    for (const fdi::DetectionEpisode& e : fdi::episodes(monitor.detections())) {
      alarm_s.push_back(e.start_s);
      alarm_channel.push_back(monitor.source_name(e.source));
    }
    // From the alignment on: after a fault the filter takes tens of seconds to forget it (its
    // alarms then are the fault's), hence only the flight before the first fault.
    const FdiScore s = score_channel_alarms(alarm_s, alarm_channel, faults, from_s, fault_free_until_s);
    m.extra["roc_detection_" + key] = s.detected;
    m.extra["roc_false_alarms_" + key] = s.false_alarms_per_hour;
    if (rate != kFdiDesignRate) continue;
    record_score(s, m);
    m.steps = static_cast<int>(updates);
    m.ns_per_step = updates ? ns / static_cast<double>(updates) : NAN;
    if (!with_trace) continue;
    // The faulty sensor's first channel: its normalised innovations (0 ± 1 without fault).
    const nav::InnovationStats* channel = r.find(faults.front().channels.front());
    if (!channel || channel->series.empty()) continue;
    Trace& t = out.trace.emplace();
    for (int i = 0; i < channel->rows; ++i)
      t.components.push_back(fmt::format("{} row {} (σ)", channel->sensor, i));
    t.truth.resize(channel->rows);
    t.estimate.resize(channel->rows);
    t.sigma.resize(channel->rows);
    for (const nav::NormalisedInnovation& n : channel->series) {
      t.t_s.push_back(n.t_s);
      for (int i = 0; i < channel->rows; ++i) {
        t.truth[i].push_back(0.0);
        t.estimate[i].push_back(n.rows(i));
        t.sigma[i].push_back(1.0);
      }
      t.nees.push_back(NAN);
      t.nis.push_back(NAN);
    }
  }
  return out;
}

}  // namespace

std::vector<EstimatorInfo> fdi_estimators() {
  std::vector<EstimatorInfo> out;
  for (const fdi::ResidualTest test : fdi::residual_tests())
    out.push_back({std::string(fdi::to_string(test)), eval::EstimatorFamily::RobustAdaptive,
                   [test](const ScenarioSpec& spec, std::uint64_t seed, bool with_trace) {
                     return fdi_run(test, spec, seed, with_trace);
                   }});
  for (EstimatorInfo& e : rotor_fault_estimators()) out.push_back(std::move(e));
  for (EstimatorInfo& e : fault_tolerant_ins_estimators()) out.push_back(std::move(e));
  for (EstimatorInfo& e : redundant_imu_estimators()) out.push_back(std::move(e));
  return out;
}

bool scored_sensor_fault(const sim::SensorFault& f) {
  return f.kind != sim::SensorFaultKind::Dropout && !channels_of(f.channel).empty();
}
std::vector<SensorFaultWindow> sensor_fault_windows(const sim::SimulationConfig& flight, double end_s) {
  std::vector<SensorFaultWindow> out;
  for (const sim::SensorFault& f : flight.sensor_faults)
    if (scored_sensor_fault(f) && f.start_s < end_s)
      out.push_back({{f.start_s, std::min(f.end_s, end_s)}, channels_of(f.channel)});
  return out;
}

FdiScore score_alarms(const std::vector<double>& alarm_s, const std::vector<FaultWindow>& faults,
                      const std::function<bool(std::size_t alarm, std::size_t fault)>& names, double from_s,
                      double first_fault_s) {
  std::vector<std::size_t> order(alarm_s.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return alarm_s[a] < alarm_s[b]; });
  double delays = 0.0, detected = 0.0, isolated = 0.0, isolations = 0.0;
  for (std::size_t f = 0; f < faults.size(); ++f) {
    const auto inside = [&](std::size_t a) {
      return alarm_s[a] >= faults[f].start_s && alarm_s[a] < faults[f].end_s;
    };
    const auto hit =
        std::find_if(order.begin(), order.end(), [&](std::size_t a) { return inside(a) && names(a, f); });
    if (hit != order.end()) {
      delays += alarm_s[*hit] - faults[f].start_s;
      ++detected;
    }
    if (const auto first = std::find_if(order.begin(), order.end(), inside); first != order.end()) {
      isolated += names(*first, f);
      ++isolations;
    }
  }
  FdiScore s;
  if (detected > 0) s.delay_s = delays / detected;
  if (!faults.empty()) s.detected = detected / static_cast<double>(faults.size());
  if (isolations > 0) s.isolated = isolated / isolations;
  const auto false_alarms = std::count_if(alarm_s.begin(), alarm_s.end(),
                                          [&](double t) { return t >= from_s && t < first_fault_s; });
  if (first_fault_s > from_s)
    s.false_alarms_per_hour = 3600.0 * static_cast<double>(false_alarms) / (first_fault_s - from_s);
  return s;
}

FdiScore score_channel_alarms(const std::vector<double>& alarm_s,
                              const std::vector<std::string>& alarm_channel,
                              const std::vector<SensorFaultWindow>& faults, double from_s,
                              double first_fault_s) {
  std::vector<FaultWindow> windows;
  for (const SensorFaultWindow& f : faults) windows.push_back(f.window);
  return score_alarms(
      alarm_s, windows,
      [&](std::size_t a, std::size_t f) {
        const std::vector<std::string>& c = faults[f].channels;
        return std::find(c.begin(), c.end(), alarm_channel[a]) != c.end();
      },
      from_s, first_fault_s);
}

void record_score(const FdiScore& s, RunMetrics& m) {
  m.rmse = m.extra["detection_delay_s"] = s.delay_s;
  m.extra["missed_detection_rate"] = 1.0 - s.detected;
  m.extra["isolation_accuracy"] = s.isolated;
  m.extra["false_alarms_per_hour"] = s.false_alarms_per_hour;
}

double first_fault_s(const sim::SimulationConfig& flight, double end_s) {
  double t = end_s;
  for (const sim::SensorFault& f : flight.sensor_faults) t = std::min(t, f.start_s);
  for (const sim::ActuatorFault& f : flight.actuator_faults) t = std::min(t, f.start_s);
  return t;
}

bool fdi_estimator_applies(const sim::SimulationConfig& flight, const std::string& estimator) {
  const auto& tests = fdi::residual_tests();
  const bool residual_test = std::find_if(tests.begin(), tests.end(), [&](fdi::ResidualTest t) {
                               return fdi::to_string(t) == estimator;
                             }) != tests.end();
  if (residual_test || is_fault_tolerant_ins_estimator(estimator))
    return std::any_of(flight.sensor_faults.begin(), flight.sensor_faults.end(), scored_sensor_fault);
  if (is_rotor_fault_estimator(estimator))
    return std::any_of(flight.actuator_faults.begin(), flight.actuator_faults.end(), scored_rotor_fault);
  if (is_redundant_imu_row(estimator)) return redundant_imu_rows_apply(flight);
  return true;
}

const std::set<std::string>& fdi_mean_extras() {
  static const std::set<std::string> keys = [] {
    std::set<std::string> k = {"detection_delay_s", "false_alarms_per_hour", "missed_detection_rate",
                               "isolation_accuracy"};
    for (const double rate : kRocRates)
      for (const char* what : {"roc_design_", "roc_detection_", "roc_false_alarms_"})
        k.insert(fmt::format("{}{:g}", what, rate));
    return k;
  }();
  return keys;
}

}  // namespace uavkf::app
