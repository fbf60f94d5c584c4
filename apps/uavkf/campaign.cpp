#include "campaign.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "control_cases.hpp"
#include "fdi_cases.hpp"
#include "flight_cases.hpp"
#include "identification_cases.hpp"
#include "json_text.hpp"
#include "progress_bar.hpp"
#include "tracking_cases.hpp"
#include "uavkf/eval/run_aggregates.hpp"

namespace uavkf::app {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

// NaN and ±∞ are written as null (JSON has no such numbers) and read back as NaN.
ordered_json number(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }
double number_of(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

ordered_json series(const std::vector<double>& v) {
  ordered_json a = ordered_json::array();
  for (double x : v) a.push_back(number(x));
  return a;
}

ordered_json to_json(const RunMetrics& m) {
  ordered_json j = {{"rmse", number(m.rmse)},
                    {"nees", number(m.nees)},
                    {"nees_inside", number(m.nees_inside)},
                    {"nis", number(m.nis)},
                    {"ns_per_step", number(m.ns_per_step)},
                    {"steps", m.steps},
                    {"rejected", m.rejected},
                    {"covariance_failures", m.covariance_failures}};
  for (const auto& [k, v] : m.extra) j["extra"][k] = number(v);
  return j;
}

RunMetrics metrics_of(const nlohmann::json& j) {
  RunMetrics m;
  m.rmse = number_of(j.at("rmse"));
  m.nees = number_of(j.at("nees"));
  m.nees_inside = number_of(j.at("nees_inside"));
  m.nis = number_of(j.at("nis"));
  m.ns_per_step = number_of(j.at("ns_per_step"));
  m.steps = j.at("steps").get<int>();
  m.rejected = j.at("rejected").get<int>();
  m.covariance_failures = j.at("covariance_failures").get<int>();
  if (j.contains("extra"))
    for (const auto& [k, v] : j.at("extra").items()) m.extra[k] = number_of(v);
  return m;
}

ordered_json to_json(const Trace& t) {
  ordered_json j = {{"components", t.components}, {"t_s", series(t.t_s)}};
  for (const auto& [key, v] :
       {std::pair{"truth", &t.truth}, {"estimate", &t.estimate}, {"sigma", &t.sigma}}) {
    ordered_json a = ordered_json::array();
    for (const auto& c : *v) a.push_back(series(c));
    j[key] = a;
  }
  j["nees"] = series(t.nees);
  j["nis"] = series(t.nis);
  if (!t.measurements.empty()) {
    ordered_json a = ordered_json::array();
    for (const auto& z : t.measurements) a.push_back(series(z));
    j["measurements"] = a;
  }
  if (!t.reference.empty()) {
    ordered_json a = ordered_json::array();
    for (const auto& c : t.reference) a.push_back(series(c));
    j["reference"] = a;
  }
  return j;
}

void write_file(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << text;
    if (!out) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  fs::rename(tmp, file);  // a run file exists whole or not at all: resuming never reads half a file
}

struct Job {
  const ScenarioSpec* spec;
  const EstimatorInfo* estimator;
  int seed_index;
  fs::path file, trace_file;
};

std::uint64_t seed_of(int seed_index) { return 1 + static_cast<std::uint64_t>(seed_index); }

// The tool itself, as its executable's size and modification time: results of another build
// are not reused.
const std::string& tool_identity() {
  static const std::string id = [] {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec) return std::string("unknown");
    const auto size = fs::file_size(exe, ec);
    const auto time = fs::last_write_time(exe, ec).time_since_epoch().count();
    return fmt::format("{}:{}", size, time);
  }();
  return id;
}

std::string fingerprint(const ScenarioSpec& spec) { return tool_identity() + "|" + spec.fingerprint(); }

// A finished run for the same scenario settings, or nothing (missing, unreadable, stale).
std::optional<RunMetrics> finished(const Job& job) {
  std::ifstream in(job.file);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("fingerprint").get<std::string>() != fingerprint(*job.spec)) return std::nullopt;
    if (job.seed_index == 0 && !fs::exists(job.trace_file)) return std::nullopt;
    return metrics_of(j.at("metrics"));
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

EstimatorSummary summarise(const ApplicationInfo& app, const EstimatorInfo& e,
                           const std::vector<RunMetrics>& runs) {
  EstimatorSummary s;
  s.estimator = e.name;
  s.family = e.family;
  s.seeds = static_cast<int>(runs.size());
  eval::FiniteMean sq, nees, inside, nis;
  std::map<std::string, eval::FiniteMean> extra_sq, extra_mean;
  std::vector<double> ns;
  for (const RunMetrics& r : runs) {
    sq.add(r.rmse * r.rmse);
    nees.add(r.nees);
    inside.add(r.nees_inside);
    nis.add(r.nis);
    ns.push_back(r.ns_per_step);
    s.rejected += r.rejected;
    s.covariance_failures += r.covariance_failures;
    for (const auto& [k, v] : r.extra) {
      if (app.mean_extras.contains(k)) {
        extra_mean[k].add(v);
      } else {
        extra_sq[k].add(v * v);
      }
    }
  }
  s.rmse = std::sqrt(sq.value());
  s.nees = nees.value();
  s.nees_inside = inside.value();
  s.nis = nis.value();
  s.ns_per_step = eval::finite_median(ns);
  for (const auto& [k, m] : extra_sq) s.extra[k] = std::sqrt(m.value());
  for (const auto& [k, m] : extra_mean) s.extra[k] = m.value();
  return s;
}

ordered_json step_interval_json(int dof) {
  const ChiSquareInterval i = eval::step_interval_95(dof);
  return {i.lower, i.upper};
}

}  // namespace

void record_consistency(const eval::RunConsistency& score, RunMetrics& m) {
  m.nees = score.mean_nees();
  m.nees_inside = score.fraction_inside();
  m.nis = score.mean_nis();
  m.covariance_failures = score.covariance_failures();
}

const std::vector<ApplicationInfo>& applications() {
  static const std::vector<ApplicationInfo> all = {
      {"tracking", "a target tracked from position (or range-bearing) fixes: the generic filters",
       "position RMSE (m)", 4, 2, tracking_estimators()},
      {"attitude", "attitude from the simulated IMU and magnetometer: Kalman AHRS and complementary filters",
       "attitude RMSE (deg)", 3, 3, attitude_flight_estimators()},
      {"ins", "the INS (IMU, GNSS, baro, mag, range, flow) on a simulated flight", "position RMSE (m)", 9, 1,
       ins_flight_estimators()},
      {"altitude",
       "height above ground from the range finder (and barometer) and the accelerometer: the altitude KF",
       "height RMSE (m)", 2, 1, altitude_flight_estimators()},
      {"identification",
       "a model's parameters from a simulated record (system identification): NEES and 'in 95%' are per "
       "parameter, over the parameters",
       "parameter RMS relative error (%)", 1, 1, identification_estimators()},
      {"fdi",
       "fault detection: the residual tests on the INS's innovations, against the scenario's sensor faults "
       "(extra: detection delay, false alarms per hour, missed detections, isolation, ROC)",
       "detection delay (s), RMS over the runs that detected", 1, 1, fdi_estimators(), fdi_mean_extras()},
      {"control",
       "closed-loop flight: a control law (PID, LQR, sliding mode) fed the truth, the INS (EKF, UKF) or the "
       "AHRS "
       "in the loop, with wind feed-forward or fault-tolerant re-allocation, scored against the reference",
       "tracking RMSE (m)", 1, 1, control_estimators(), control_mean_extras(), control_table_extras()},
  };
  return all;
}

const ApplicationInfo& application(const std::string& name) {
  for (const ApplicationInfo& a : applications())
    if (a.name == name) return a;
  throw std::invalid_argument("no application '" + name + "'");
}

CampaignResult run_campaign(const Suite& suite, const CampaignOptions& options) {
  const fs::path dir = options.output_dir;
  std::vector<Job> jobs;
  for (const ScenarioSpec& spec : suite.scenarios) {
    const ApplicationInfo& app = application(spec.application);
    for (const std::string& name : spec.estimators) {
      const auto e = std::find_if(app.estimators.begin(), app.estimators.end(),
                                  [&](const EstimatorInfo& x) { return x.name == name; });
      if (e == app.estimators.end()) throw std::invalid_argument(spec.name + ": no estimator '" + name + "'");
      for (int s = 0; s < suite.seeds; ++s)
        jobs.push_back({&spec, &*e, s,
                        dir / "runs" / slug(spec.name) / slug(name) / fmt::format("seed-{:04d}.json", s),
                        dir / "traces" / slug(spec.name) / (slug(name) + ".json")});
    }
  }

  CampaignResult result;
  result.suite = suite.name;
  std::vector<std::optional<RunMetrics>> metrics(jobs.size());
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    metrics[i] = finished(jobs[i]);
    if (metrics[i]) {
      ++result.runs_reused;
    } else {
      todo.push_back(i);
    }
  }
  result.runs_done = static_cast<int>(todo.size());

  ProgressBar bar(static_cast<int>(todo.size()), options.progress);
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::string first_error;
  auto worker = [&] {
    for (std::size_t t; (t = next.fetch_add(1)) < todo.size();) {
      const Job& job = jobs[todo[t]];
      try {
        RunOutput out = job.estimator->run(*job.spec, seed_of(job.seed_index), job.seed_index == 0);
        if (out.trace) write_file(job.trace_file, json_text(to_json(*out.trace)));
        const ordered_json j = {{"scenario", job.spec->name},
                                {"estimator", job.estimator->name},
                                {"seed", seed_of(job.seed_index)},
                                {"fingerprint", fingerprint(*job.spec)},
                                {"metrics", to_json(out.metrics)}};
        write_file(job.file, json_text(j, 1));
        metrics[todo[t]] = out.metrics;
      } catch (const std::exception& e) {
        const std::lock_guard lock(error_mutex);
        if (first_error.empty())
          first_error = fmt::format("{} / {}: {}", job.spec->name, job.estimator->name, e.what());
        next = todo.size();  // stop handing out runs; the finished ones are kept for a resume
      }
      bar.tick(fmt::format("{} / {}", job.spec->name, job.estimator->name));
    }
  };
  const int threads =
      options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  {
    std::vector<std::jthread> pool;
    for (int i = 0; i < std::min<int>(threads, std::max<int>(1, static_cast<int>(todo.size()))); ++i)
      pool.emplace_back(worker);
  }
  if (!first_error.empty()) throw std::runtime_error(first_error);

  std::size_t i = 0;
  for (const ScenarioSpec& spec : suite.scenarios) {
    ScenarioSummary s;
    s.spec = spec;
    s.app = &application(spec.application);
    for (std::size_t e = 0; e < spec.estimators.size(); ++e) {
      std::vector<RunMetrics> runs;
      for (int k = 0; k < suite.seeds; ++k, ++i) runs.push_back(*metrics[i]);
      s.estimators.push_back(summarise(*s.app, *jobs[i - 1].estimator, runs));
    }
    result.scenarios.push_back(std::move(s));
  }

  write_file(dir / "results.json", json_text(to_json(result), 2));
  std::string csv =
      "scenario,application,condition,estimator,family,seeds,rmse,nees,"
      "nees_inside,nis,ns_per_step,rejected,covariance_failures\n";
  for (const ScenarioSummary& s : result.scenarios)
    for (const EstimatorSummary& e : s.estimators)
      csv += fmt::format("\"{}\",{},{},\"{}\",{},{},{},{},{},{},{},{},{}\n", s.spec.name, s.spec.application,
                         s.spec.condition, e.estimator, eval::to_string(e.family), e.seeds, e.rmse, e.nees,
                         e.nees_inside, e.nis, e.ns_per_step, e.rejected, e.covariance_failures);
  write_file(dir / "results.csv", csv);
  std::string runs_csv = "scenario,estimator,seed,rmse,nees,nees_inside,nis,ns_per_step,steps,rejected\n";
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    const RunMetrics& m = *metrics[j];
    runs_csv += fmt::format("\"{}\",\"{}\",{},{},{},{},{},{},{},{}\n", jobs[j].spec->name,
                            jobs[j].estimator->name, seed_of(jobs[j].seed_index), m.rmse, m.nees,
                            m.nees_inside, m.nis, m.ns_per_step, m.steps, m.rejected);
  }
  write_file(dir / "runs.csv", runs_csv);
  return result;
}

ordered_json to_json(const CampaignResult& r) {
  ordered_json j = {{"suite", r.suite}, {"runs_done", r.runs_done}, {"runs_reused", r.runs_reused}};
  j["scenarios"] = ordered_json::array();
  for (const ScenarioSummary& s : r.scenarios) {
    ordered_json sj = {{"name", s.spec.name},
                       {"slug", slug(s.spec.name)},
                       {"application", s.spec.application},
                       {"application_description", s.app->description},
                       {"condition", s.spec.condition},
                       {"case", s.spec.tracking_case},
                       {"flight", s.spec.flight_source},
                       {"identification_config", s.spec.identification_source},
                       {"rmse_label", s.app->rmse_label},
                       {"nees_dof", s.app->nees_dof},
                       {"nis_dof", s.app->nis_dof},
                       {"nees_step_interval", step_interval_json(s.app->nees_dof)},
                       {"nis_step_interval", step_interval_json(s.app->nis_dof)}};
    sj["estimators"] = ordered_json::array();
    for (const EstimatorSummary& e : s.estimators) {
      ordered_json ej = {{"name", e.estimator},
                         {"slug", slug(e.estimator)},
                         {"family", eval::to_string(e.family)},
                         {"seeds", e.seeds},
                         {"rmse", number(e.rmse)},
                         {"nees", number(e.nees)},
                         {"nees_inside", number(e.nees_inside)},
                         {"nis", number(e.nis)},
                         {"ns_per_step", number(e.ns_per_step)},
                         {"rejected", e.rejected},
                         {"covariance_failures", e.covariance_failures}};
      for (const auto& [k, v] : e.extra) ej["extra"][k] = number(v);
      sj["estimators"].push_back(ej);
    }
    j["scenarios"].push_back(sj);
  }
  return j;
}

}  // namespace uavkf::app
