#include "replay_command.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "ins_residual_tests.hpp"
#include "json_text.hpp"
#include "uavkf/io/px4_log.hpp"
#include "uavkf/io/px4_replay_csv.hpp"
#include "uavkf/nav/ins_replay.hpp"

namespace uavkf::app {
namespace {

namespace fs = std::filesystem;

struct Loaded {
  FlightLog log;
  io::Px4Estimate estimate;  ///< empty for the CSV set
  std::vector<std::string> missing;
  double mag_declination_deg = NAN;  ///< the log's EKF2_MAG_DECL
};

Loaded load(const fs::path& path) {
  Loaded l;
  if (fs::is_directory(path)) {
    io::Px4ReplayLog r = io::read_px4_replay_csv(path);
    l.log = std::move(r.log);
  } else {
    // A message type the ULog specification does not define is an error by default (in
    // practice, corruption); a newer PX4 may write new ones, which the spec says to skip:
    // replay such a log with them skipped, and say so.
    io::Px4Log r;
    try {
      r = io::read_px4_log(path);
    } catch (const io::FormatError& e) {
      if (std::string_view(e.what()).find("unknown message type") == std::string_view::npos) throw;
      r = io::read_px4_log(path, io::UlogOptions{.skip_unknown_types = true});
      r.missing.push_back(fmt::format("unknown message types skipped ({})", e.what()));
    }
    l.log = std::move(r.log);
    l.estimate = std::move(r.estimate);
    l.mag_declination_deg = r.mag_declination_deg;
    l.missing = std::move(r.missing);
  }
  if (l.log.gnss.empty()) l.missing.push_back("no GNSS");
  if (l.log.baro.empty()) l.missing.push_back("no barometer");
  if (l.log.mag.empty()) l.missing.push_back("no magnetometer");
  std::sort(l.missing.begin(), l.missing.end());
  l.missing.erase(std::unique(l.missing.begin(), l.missing.end()), l.missing.end());
  return l;
}

// Agreement with PX4's onboard estimate: RMS of the attitude difference (deg) and of the
// velocity difference (m/s), each PX4 sample against our estimate at the IMU sample nearest
// before it.
struct Agreement {
  double attitude_deg = NAN, velocity_mps = NAN;
  int attitude_samples = 0, velocity_samples = 0;
};

// The track point at or last before t; nullptr before the track.
const nav::InsTrackPoint* at_or_before(const std::vector<nav::InsTrackPoint>& track, double t) {
  auto it = std::upper_bound(track.begin(), track.end(), t,
                             [](double v, const nav::InsTrackPoint& p) { return v < p.t_s; });
  if (it == track.begin()) return nullptr;
  return &*(it - 1);
}

Agreement agreement(const std::vector<nav::InsTrackPoint>& track, const io::Px4Estimate& px4) {
  Agreement a;
  auto at = [&](double t) { return at_or_before(track, t); };
  double sq = 0.0;
  for (const io::Px4AttitudeSample& s : px4.attitude) {
    const nav::InsTrackPoint* p = at(s.t_s);
    if (!p || !s.q_nb.coeffs().allFinite()) continue;
    const double angle = 2.0 * std::acos(std::min(1.0, std::abs((p->q_nb.conjugate() * s.q_nb).w())));
    sq += angle * angle;
    ++a.attitude_samples;
  }
  if (a.attitude_samples) a.attitude_deg = std::sqrt(sq / a.attitude_samples) * 180.0 / M_PI;
  sq = 0.0;
  for (const io::Px4PositionSample& s : px4.local_position) {
    const nav::InsTrackPoint* p = at(s.t_s);
    if (!p || !s.v_n.allFinite()) continue;
    sq += (p->v_n - s.v_n).squaredNorm();
    ++a.velocity_samples;
  }
  if (a.velocity_samples) a.velocity_mps = std::sqrt(sq / a.velocity_samples);
  return a;
}

nlohmann::json agreement_json(const Agreement& a) {
  return {{"attitude_rms_deg", a.attitude_deg},
          {"attitude_samples", a.attitude_samples},
          {"velocity_rms_mps", a.velocity_mps},
          {"velocity_samples", a.velocity_samples}};
}

// The GNSS fixes the replay fused after its first (which only placed the position) against a
// track, each at the track point at or before its time: RMS of the horizontal position and of
// the velocity difference, and of the horizontal position per axis in the receiver's reported
// accuracy (a receiver's first fixes can wander tens of metres, reported as such). The
// reference a log without PX4's estimate has.
struct GnssResiduals {
  double horizontal_position_m = NAN, velocity_mps = NAN, horizontal_position_normalised = NAN;
  int fixes = 0;
};

GnssResiduals gnss_residuals(const std::vector<nav::InsTrackPoint>& track, const FlightLog& log,
                             const nav::InsReplayResult& r, const nav::InsReplayOptions& o) {
  GnssResiduals g;
  if (r.gnss_position_reset_s < 0.0) return g;
  double sp = 0.0, sv = 0.0, sn = 0.0;
  for (const GnssSample& fix : log.gnss) {
    if (fix.t_s <= r.gnss_position_reset_s || !(fix.horizontal_accuracy_m > 0.0) ||
        !(fix.horizontal_accuracy_m <= o.gnss_max_horizontal_accuracy_m) || !fix.p_n.allFinite() ||
        !fix.v_n.allFinite())
      continue;
    if (std::any_of(o.gnss_outages.begin(), o.gnss_outages.end(),
                    [&](const nav::TimeWindow& w) { return fix.t_s >= w.start_s && fix.t_s < w.end_s; }))
      continue;
    const nav::InsTrackPoint* p = at_or_before(track, fix.t_s);
    if (!p) continue;
    sp += (p->p_n - fix.p_n).head<2>().squaredNorm();
    sn += (p->p_n - fix.p_n).head<2>().squaredNorm() /
          (2.0 * fix.horizontal_accuracy_m * fix.horizontal_accuracy_m);
    sv += (p->v_n - fix.v_n).squaredNorm();
    ++g.fixes;
  }
  if (g.fixes) {
    g.horizontal_position_m = std::sqrt(sp / g.fixes);
    g.velocity_mps = std::sqrt(sv / g.fixes);
    g.horizontal_position_normalised = std::sqrt(sn / g.fixes);
  }
  return g;
}

nlohmann::json residuals_json(const GnssResiduals& g) {
  return {{"horizontal_position_rms_m", g.horizontal_position_m},
          {"horizontal_position_rms_per_reported_accuracy", g.horizontal_position_normalised},
          {"velocity_rms_mps", g.velocity_mps},
          {"fixes", g.fixes}};
}

// The filtered track at the smoothed track's epochs (each a time of the filtered track): the
// two are compared at the same times.
std::vector<nav::InsTrackPoint> at_epochs(const std::vector<nav::InsTrackPoint>& track,
                                          const std::vector<nav::InsTrackPoint>& epochs) {
  std::vector<nav::InsTrackPoint> out;
  out.reserve(epochs.size());
  for (const nav::InsTrackPoint& e : epochs)
    if (const nav::InsTrackPoint* p = at_or_before(track, e.t_s)) out.push_back(*p);
  return out;
}

// The outage run against the run with every fix, at the fix that ends each outage: how far
// the dead-reckoned position had drifted (horizontal, m), and the largest drift within it.
struct OutageDrift {
  nav::OutageReturn at_return;
  double drift_at_return_m = NAN, max_drift_m = NAN;
};

std::vector<OutageDrift> outage_drift(const nav::InsReplayResult& cut, const nav::InsReplayResult& full) {
  std::vector<OutageDrift> out;
  for (const nav::OutageReturn& o : cut.outage_returns) {
    OutageDrift d{o};
    double worst = 0.0;
    for (std::size_t k = 0; k < cut.track.size() && k < full.track.size(); ++k) {
      const double t = cut.track[k].t_s;
      if (t < o.outage.start_s || t > (std::isfinite(o.fix_s) ? o.fix_s : o.outage.end_s)) continue;
      const double e = (cut.track[k].p_n - full.track[k].p_n).head<2>().norm();
      worst = std::max(worst, e);
      d.drift_at_return_m = e;  // the last one before the fix is fused
    }
    d.max_drift_m = worst;
    out.push_back(d);
  }
  return out;
}

double learned_declination_deg(const nav::InsReplayResult& r) {
  return std::atan2(r.earth_field_n.y(), r.earth_field_n.x()) * 180.0 / std::numbers::pi;
}

// The wind track's last value and its mean from the first GNSS fix on (before it the wind
// and the velocity are not told apart).
nlohmann::json wind_summary(const nav::InsReplayResult& r) {
  Vec<2> sum = Vec<2>::Zero(), last = Vec<2>::Constant(NAN);
  int n = 0;
  for (std::size_t k = 0; k < r.track_wind_ne.size(); ++k) {
    const Vec<2>& wind_ne = r.track_wind_ne[k];
    if (!wind_ne.allFinite()) continue;
    last = wind_ne;
    if (r.gnss_position_reset_s >= 0.0 && r.track[k].t_s >= r.gnss_position_reset_s) {
      sum += wind_ne;
      ++n;
    }
  }
  const Vec<2> mean = n ? Vec<2>(sum / n) : Vec<2>::Constant(NAN);
  return {{"end", {last(0), last(1)}}, {"mean_after_first_fix", {mean(0), mean(1)}}};
}

nlohmann::json detections_json(const fdi::ResidualMonitor& m) {
  nlohmann::json list = nlohmann::json::array();
  for (const fdi::Detection& d : m.detections())
    list.push_back({{"t_s", d.t_s},
                    {"source", m.source_name(d.source)},
                    {"test", fdi::to_string(d.test)},
                    {"axis", d.axis},
                    {"statistic", d.statistic},
                    {"threshold", d.threshold},
                    {"direction", d.direction}});
  const fdi::ResidualTestOptions& o = m.options();
  std::vector<std::string> tests;
  for (const fdi::ResidualTest t : o.tests) tests.emplace_back(fdi::to_string(t));
  return {{"detections", list},
          {"fdi",
           {{"false_alarms_per_hour", o.false_alarms_per_hour},
            {"shift_sigma", o.shift_sigma},
            {"window", o.window},
            {"glr_window", o.glr_window},
            {"tests", tests}}}};
}

// Per channel and test: how many detections, in how many episodes (alarms less than
// fdi::kEpisodeGapS apart are one), the first and the last; then the episodes.
void print_detections(const fdi::ResidualMonitor& m) {
  const fdi::ResidualTestOptions& o = m.options();
  const std::vector<fdi::DetectionEpisode> episodes = fdi::episodes(m.detections());
  fmt::print(
      "\n  residual tests ({:g} false alarm per hour per test and sensor): {} detections in {} episodes\n",
      o.false_alarms_per_hour, m.detections().size(), episodes.size());
  struct Row {
    int alarms = 0, episodes = 0;
    double first = NAN, last = NAN;
  };
  std::map<std::pair<std::size_t, fdi::ResidualTest>, Row> by;
  for (const fdi::DetectionEpisode& e : episodes) {
    Row& r = by[{e.source, e.test}];
    r.alarms += e.alarms;
    ++r.episodes;
    r.first = std::isnan(r.first) ? e.start_s : std::min(r.first, e.start_s);
    r.last = std::isnan(r.last) ? e.end_s : std::max(r.last, e.end_s);
  }
  fmt::print("  {:<14} {:<12} {:>7} {:>9} {:>10} {:>10}\n", "sensor", "test", "alarms", "episodes",
             "first (s)", "last (s)");
  for (const auto& [key, r] : by)
    fmt::print("  {:<14} {:<12} {:>7} {:>9} {:>10.1f} {:>10.1f}\n", m.source_name(key.first),
               fdi::to_string(key.second), r.alarms, r.episodes, r.first, r.last);
  constexpr std::size_t kListed = 40;
  fmt::print("  episodes (alarms < {:g} s apart), first {}:\n", fdi::kEpisodeGapS,
             std::min(kListed, episodes.size()));
  for (std::size_t i = 0; i < std::min(kListed, episodes.size()); ++i) {
    const fdi::DetectionEpisode& e = episodes[i];
    fmt::print("  {:>9.2f} .. {:>9.2f} s  {:<14} {:<12} {:<6} {:>5} alarms, peak {:.3g}x threshold\n",
               e.start_s, e.end_s, m.source_name(e.source), fdi::to_string(e.test),
               e.axis < 0 ? "" : fmt::format("row {}", e.axis), e.alarms, e.peak_ratio);
  }
  if (episodes.size() > kListed)
    fmt::print("  ... {} more (--json lists every detection)\n", episodes.size() - kListed);
}

}  // namespace

void replay_command(const ReplayOptions& options) {
  const Loaded l = load(options.log);
  nav::InsReplayOptions ro;
  ro.use_flow = options.use_flow;
  ro.use_range = options.use_range;
  ro.mag_wind_states = options.mag_wind;
  ro.smooth = options.smooth;
  ro.record_innovations = options.fdi;
  if (!options.fault_response.empty())
    ro.fault_exclusion = fdi::AidExclusionOptions{.response = options.fault_response == "scale-noise"
                                                                  ? fdi::FaultResponse::ScaleNoise
                                                                  : fdi::FaultResponse::Exclude};
  if (std::isinf(options.declination_deg) || std::abs(options.declination_deg) > 180.0)
    throw std::invalid_argument(
        fmt::format("--declination {}: expected degrees in [-180, 180]", options.declination_deg));
  const double declination_deg =
      std::isfinite(options.declination_deg) ? options.declination_deg : l.mag_declination_deg;
  const std::string declination_source = std::isfinite(options.declination_deg) ? "--declination"
                                         : std::isfinite(l.mag_declination_deg) ? "the log's EKF2_MAG_DECL"
                                                                                : "unknown";
  // Unknown: 0. Leaving the 24-state field's direction loose for GNSS to correct was tried on
  // the PX4 replay set and did worse (it settled 21° from the best-fitting declination).
  if (std::isfinite(declination_deg)) ro.ins.declination_rad = declination_deg * std::numbers::pi / 180.0;
  for (const auto& [start, duration] : options.gnss_outages) {
    if (!(duration > 0.0) || !std::isfinite(start))
      throw std::invalid_argument(
          fmt::format("--gnss-outage {} {}: the duration must be > 0 s", start, duration));
    ro.gnss_outages.push_back({start, start + duration});
  }
  // What the replay cannot work with (no IMU samples, nothing to level on) names the log.
  const auto replay = [&](const nav::InsReplayOptions& with) {
    try {
      return nav::replay_ins(l.log, with);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.log.string() + ": " + e.what());
    }
  };
  const nav::InsReplayResult r = replay(ro);
  std::vector<OutageDrift> drift;
  if (!ro.gnss_outages.empty()) {
    nav::InsReplayOptions full = ro;
    full.gnss_outages.clear();
    full.smooth = false;  // only its track is compared
    drift = outage_drift(r, replay(full));
  }
  const Agreement a = agreement(r.track, l.estimate);
  // The smoothed track and the filtered one at the same epochs, against the same references.
  const std::vector<nav::InsTrackPoint> filtered_at_epochs = at_epochs(r.track, r.smoothed_track);
  const Agreement a_filtered = agreement(filtered_at_epochs, l.estimate),
                  a_smoothed = agreement(r.smoothed_track, l.estimate);
  const GnssResiduals g_filtered = gnss_residuals(filtered_at_epochs, l.log, r, ro),
                      g_smoothed = gnss_residuals(r.smoothed_track, l.log, r, ro);
  const double duration = l.log.imu.back().t_s - l.log.imu.front().t_s;
  std::optional<fdi::ResidualMonitor> monitor;
  if (options.fdi) {
    fdi::ResidualTestOptions to;
    to.false_alarms_per_hour = options.fdi_false_alarms_per_hour;
    monitor = test_ins_residuals(r, to);
  }
  if (options.json) {  // NaN (nothing to report) is written as null
    nlohmann::json j;
    j["log"] = options.log.string();
    j["duration_s"] = duration;
    j["imu_samples"] = l.log.imu.size();
    j["missing"] = l.missing;
    j["first_gnss_fix_s"] = r.first_gnss_fix_s < 0 ? NAN : r.first_gnss_fix_s;
    j["gnss_position_reset_s"] = r.gnss_position_reset_s < 0 ? NAN : r.gnss_position_reset_s;
    j["imu_gaps"] = {{"count", r.imu_gaps.count},
                     {"seconds", r.imu_gaps.seconds},
                     {"longest_s", r.imu_gaps.longest_s},
                     {"first_s", r.imu_gaps.first_s}};
    const nav::NonFiniteSamples& nf = r.non_finite;
    j["non_finite_samples"] = {{"imu", nf.imu},     {"gnss", nf.gnss}, {"baro", nf.baro}, {"mag", nf.mag},
                               {"range", nf.range}, {"flow", nf.flow}, {"uwb", nf.uwb}};
    j["log_start_s"] = l.log.imu.front().t_s;
    for (const nav::InnovationStats& s : r.sensors) {
      j["sensors"][s.sensor] = {{"samples", s.samples},
                                {"accepted", s.accepted},
                                {"rejected", s.rejected},
                                {"innovation_rms", (s.innovation_rms())},
                                {"normalised_innovation_rms", (s.normalised_innovation_rms())},
                                {"test_ratio_median", (s.test_ratio_median())},
                                {"test_ratio_max", (s.test_ratio_max())},
                                {"fraction_test_ratio_below_1", (s.fraction_test_ratio_below_1())}};
    }
    for (const OutageDrift& d : drift)
      j["gnss_outages"].push_back({{"start_s", d.at_return.outage.start_s},
                                   {"end_s", d.at_return.outage.end_s},
                                   {"first_fix_after_s", d.at_return.fix_s},
                                   {"horizontal_innovation_at_return_m", d.at_return.horizontal_innovation_m},
                                   {"drift_at_return_m", d.drift_at_return_m},
                                   {"max_drift_m", d.max_drift_m}});
    j["declination"] = {{"deg", std::isfinite(declination_deg) ? declination_deg : 0.0},
                        {"source", declination_source}};
    if (options.mag_wind) {
      j["wind_ne_mps"] = wind_summary(r);
      j["learned_declination_deg"] = learned_declination_deg(r);
    }
    j["px4_agreement"] = agreement_json(a);
    if (options.smooth) {
      j["filtered_at_smoothed_epochs"] = {{"px4_agreement", agreement_json(a_filtered)},
                                          {"gnss_residuals", residuals_json(g_filtered)}};
      j["smoothed"] = {{"epochs", r.smoothed_track.size()},
                       {"segments", r.smoothing_segments},
                       {"px4_agreement", agreement_json(a_smoothed)},
                       {"gnss_residuals", residuals_json(g_smoothed)}};
    }
    if (monitor) j.update(detections_json(*monitor));
    if (ro.fault_exclusion) {
      j["fault_intervals"] = nlohmann::json::array();
      for (const nav::FaultInterval& f : r.fault_intervals)
        j["fault_intervals"].push_back(
            {{"channel", f.channel}, {"start_s", f.start_s}, {"end_s", f.end_s}, {"alarms", f.alarms}});
    }
    fmt::print("{}\n", json_text(j, 2));
    return;
  }
  fmt::print("replay of {}: {:.1f} s, {} IMU samples\n", options.log.string(), duration, l.log.imu.size());
  fmt::print("  missing: {}\n",
             l.missing.empty() ? std::string("nothing") : fmt::format("{}", fmt::join(l.missing, ", ")));
  // Log time (some logs, e.g. PX4 SITL's, count from the Unix epoch) and time into the log.
  if (r.gnss_position_reset_s >= 0)
    fmt::print(
        "  GNSS position placed by the fix at {:.1f} s ({:.1f} s into the log); first fix fused {}\n",
        r.gnss_position_reset_s, r.gnss_position_reset_s - l.log.imu.front().t_s,
        r.first_gnss_fix_s >= 0 ? fmt::format("at {:.1f} s", r.first_gnss_fix_s) : std::string("none"));
  if (r.imu_gaps.count)
    fmt::print(
        "  IMU gaps not integrated (interval not in (0, {:g}] s): {}, {:.3f} s of log time, the first at "
        "{:.3f} s\n",
        ro.max_imu_interval_s, r.imu_gaps.count, r.imu_gaps.seconds, r.imu_gaps.first_s);
  if (const nav::NonFiniteSamples& nf = r.non_finite; nf.total())
    fmt::print("  non-finite samples skipped: imu {}, gnss {}, baro {}, mag {}, range {}, flow {}, uwb {}\n",
               nf.imu, nf.gnss, nf.baro, nf.mag, nf.range, nf.flow, nf.uwb);
  fmt::print("\n  {:<14} {:>8} {:>8} {:>8} {:>14} {:>12} {:>12} {:>10}\n", "sensor", "samples", "accepted",
             "rejected", "innov. RMS", "norm. RMS", "ratio med.", "ratio < 1");
  auto num = [](double v, const char* format) {
    return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string("-");
  };
  for (const nav::InnovationStats& s : r.sensors) {
    if (s.samples == 0) continue;
    fmt::print("  {:<14} {:>8} {:>8} {:>8} {:>14} {:>12} {:>12} {:>10}\n", s.sensor, s.samples, s.accepted,
               s.rejected, num(s.innovation_rms(), "{:.3f}"), num(s.normalised_innovation_rms(), "{:.3f}"),
               num(s.test_ratio_median(), "{:.3f}"), num(100.0 * s.fraction_test_ratio_below_1(), "{:.1f}%"));
  }
  for (const OutageDrift& d : drift)
    fmt::print(
        "\n  GNSS cut out {:.1f}-{:.1f} s: first fix after it at {} s, {} m from the estimate; drift from "
        "the\n"
        "  replay with every fix {} m when it returns ({} m at most)\n",
        d.at_return.outage.start_s, d.at_return.outage.end_s, num(d.at_return.fix_s, "{:.1f}"),
        num(d.at_return.horizontal_innovation_m, "{:.2f}"), num(d.drift_at_return_m, "{:.2f}"),
        num(d.max_drift_m, "{:.2f}"));
  if (options.mag_wind) {
    const nlohmann::json w = wind_summary(r);
    fmt::print("\n  declination {:.1f} deg ({}); the Earth-field state's at the end {:.1f} deg\n",
               std::isfinite(declination_deg) ? declination_deg : 0.0, declination_source,
               learned_declination_deg(r));
    fmt::print(
        "  wind estimate (north, east) at the end {:.2f}, {:.2f} m/s; mean from the first fix {:.2f}, {:.2f} "
        "m/s\n",
        w["end"][0].get<double>(), w["end"][1].get<double>(), w["mean_after_first_fix"][0].get<double>(),
        w["mean_after_first_fix"][1].get<double>());
  }
  if (a.attitude_samples || a.velocity_samples)
    fmt::print(
        "\n  against PX4's onboard estimate: attitude {} deg RMS ({} samples), velocity {} m/s RMS ({} "
        "samples)\n",
        num(a.attitude_deg, "{:.2f}"), a.attitude_samples, num(a.velocity_mps, "{:.3f}"), a.velocity_samples);
  else
    fmt::print("\n  the log has no onboard estimate to compare with\n");
  if (options.smooth) {
    fmt::print("\n  RTS-smoothed track ({} epochs, {} segments) and the filtered one at the same epochs:\n",
               r.smoothed_track.size(), r.smoothing_segments);
    fmt::print("  {:<44} {:>10} {:>10}\n", "", "filtered", "smoothed");
    auto row = [&](const char* what, double filtered, double smoothed, const char* format) {
      fmt::print("  {:<44} {:>10} {:>10}\n", what, num(filtered, format), num(smoothed, format));
    };
    row("PX4 estimate: attitude RMS (deg)", a_filtered.attitude_deg, a_smoothed.attitude_deg, "{:.2f}");
    row("PX4 estimate: velocity RMS (m/s)", a_filtered.velocity_mps, a_smoothed.velocity_mps, "{:.3f}");
    row(fmt::format("GNSS ({} fixes): horizontal position RMS (m)", g_smoothed.fixes).c_str(),
        g_filtered.horizontal_position_m, g_smoothed.horizontal_position_m, "{:.3f}");
    row("GNSS: the same in its reported accuracy", g_filtered.horizontal_position_normalised,
        g_smoothed.horizontal_position_normalised, "{:.3f}");
    row("GNSS: velocity RMS (m/s)", g_filtered.velocity_mps, g_smoothed.velocity_mps, "{:.3f}");
  }
  if (monitor) print_detections(*monitor);
  if (ro.fault_exclusion) {
    fmt::print("\n  fault handling ({}, CUSUM at {:g} false alarm per hour per channel): {} intervals\n",
               options.fault_response, ro.fault_exclusion->false_alarms_per_hour, r.fault_intervals.size());
    for (const nav::FaultInterval& f : r.fault_intervals)
      fmt::print("  {:<14} {:>9.2f} .. {:>9} s  {:>5} alarms\n", f.channel, f.start_s, num(f.end_s, "{:.2f}"),
                 f.alarms);
  }
  fmt::print(
      "  (innovation RMS in the sensor's unit: m, m/s, rad for mag heading and rad/s for flow; normalised\n"
      "   RMS is 1 for a consistent filter; test ratio = innovation² / (gate² S) per scalar)\n");
}

}  // namespace uavkf::app
