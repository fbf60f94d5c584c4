#include "attitude_bench_command.hpp"

#include "attitude_estimators.hpp"
#include "json_text.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "uavkf/eval/attitude_error.hpp"
#include "uavkf/io/broad.hpp"
#include "uavkf/io/input_file.hpp"

namespace uavkf::app {
namespace {

namespace fs = std::filesystem;

// The least specific force a sample of a trial in Earth's gravity has (a free fall reads 0).
constexpr double kMinSpecificForceMps2 = 1.0;

struct Rmse {
  double total = NAN, heading = NAN, inclination = NAN, inclination_6d = NAN;
};

// The authors' per-trial numbers (total, heading, inclination) from DIR/baseline_results.
std::map<std::string, Rmse> published(const fs::path& file) {
  std::map<std::string, Rmse> out;
  if (!io::path_exists(file)) return out;  // optional; present, it must be a regular file of at most 8 MiB
  const std::string text = io::read_text_file(file);
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    for (const auto& [trial, v] : j.at("trials").items()) {
      const auto& p = v.at("tagp_parameters");
      out[trial] = {p.at("total_rmse_deg").get<double>(), p.at("heading_rmse_deg").get<double>(),
                    p.at("inclination_rmse_deg").get<double>()};
    }
  } catch (const nlohmann::json::exception& e) {
    throw io::FormatError(file.string() + ": " + e.what());
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

std::string rmse_cell(double v) { return std::isfinite(v) ? fmt::format("{:.2f}", v) : "n/a"; }

}  // namespace

const std::vector<std::string>& attitude_estimator_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const AttitudeEstimator& e : attitude_estimators()) n.push_back(e.name);
    return n;
  }();
  return names;
}

void attitude_bench_command(const AttitudeBenchOptions& options) {
  std::vector<const AttitudeEstimator*> chosen;
  for (const AttitudeEstimator& e : attitude_estimators())
    if (options.estimators.empty() ||
        std::find(options.estimators.begin(), options.estimators.end(), e.name) != options.estimators.end())
      chosen.push_back(&e);
  const std::vector<fs::path> files = io::list_broad_trials(options.broad_dir);
  if (files.empty()) throw std::invalid_argument(options.broad_dir.string() + ": no *.hdf5 BROAD trials");
  const auto madgwick =
      published(options.broad_dir / "baseline_results" / "results_madgwick_average_rmse.json");
  const auto mahony = published(options.broad_dir / "baseline_results" / "results_mahony_average_rmse.json");

  std::vector<std::string> trials;
  std::vector<std::vector<Rmse>> results(chosen.size());  // [estimator][trial]
  for (const fs::path& f : files) {
    const io::BroadTrial trial = io::read_broad_trial(f);
    if (trial.log.imu.empty() || trial.log.mag.size() != trial.log.imu.size())
      throw io::FormatError(f.string() + ": expected one magnetometer sample per IMU sample");
    // An estimator scored on IMU data without gravity in it (zeros, NaN) would print an RMSE
    // of 90-180 deg as if it had been measured: such a trial is refused instead.
    const auto usable = std::count_if(trial.log.imu.begin(), trial.log.imu.end(), [](const ImuSample& s) {
      return s.gyro_radps.allFinite() && s.accel_mps2.allFinite() &&
             s.accel_mps2.norm() > kMinSpecificForceMps2;
    });
    if (2 * static_cast<std::size_t>(usable) < trial.log.imu.size())
      throw io::FormatError(
          fmt::format("{}: the IMU data cannot be used: {} of {} samples have a finite gyro and an "
                      "accelerometer above {} "
                      "m/s^2 (gravity to level on)",
                      f.string(), usable, trial.log.imu.size(), kMinSpecificForceMps2));
    trials.push_back(trial.name);
    if (!options.json) fmt::print(stderr, "  {} ...\n", trial.name);
    for (std::size_t e = 0; e < chosen.size(); ++e) {
      const eval::AttitudeRmse r9 =
          eval::broad_attitude_rmse(chosen[e]->run(trial.log, true).q_nb, trial.log.truth, trial.movement);
      const eval::AttitudeRmse r6 =
          eval::broad_attitude_rmse(chosen[e]->run(trial.log, false).q_nb, trial.log.truth, trial.movement);
      results[e].push_back(
          {r9.total_rmse_deg, r9.heading_rmse_deg, r9.inclination_rmse_deg, r6.inclination_rmse_deg});
    }
  }

  auto average = [](const std::vector<Rmse>& rows, double Rmse::*field) {
    std::vector<double> v;
    for (const Rmse& r : rows) v.push_back(r.*field);
    return mean_of(v);
  };
  auto published_rows = [&](const std::map<std::string, Rmse>& source) {
    std::vector<Rmse> rows;
    for (const std::string& t : trials) rows.push_back(source.count(t) ? source.at(t) : Rmse{});
    return rows;
  };
  const std::vector<Rmse> pub_madgwick = published_rows(madgwick), pub_mahony = published_rows(mahony);

  if (options.json) {
    nlohmann::json j;
    auto entry = [&](const std::vector<Rmse>& rows, bool with_6d) {
      nlohmann::json e;
      for (std::size_t t = 0; t < trials.size(); ++t) {
        nlohmann::json r = {{"total_rmse_deg", rows[t].total},
                            {"heading_rmse_deg", rows[t].heading},
                            {"inclination_rmse_deg", rows[t].inclination}};
        if (with_6d) r["inclination_6d_rmse_deg"] = rows[t].inclination_6d;
        e["trials"][trials[t]] = r;
      }
      e["average"] = {{"total_rmse_deg", average(rows, &Rmse::total)},
                      {"heading_rmse_deg", average(rows, &Rmse::heading)},
                      {"inclination_rmse_deg", average(rows, &Rmse::inclination)}};
      if (with_6d) e["average"]["inclination_6d_rmse_deg"] = average(rows, &Rmse::inclination_6d);
      return e;
    };
    for (std::size_t e = 0; e < chosen.size(); ++e)
      j["estimators"][chosen[e]->name] = entry(results[e], true);
    if (!madgwick.empty()) j["published"]["madgwick"] = entry(pub_madgwick, false);
    if (!mahony.empty()) j["published"]["mahony"] = entry(pub_mahony, false);
    fmt::print("{}\n", json_text(j, 2));
    return;
  }

  // One table per metric: trials down, estimators (then the published ones) across.
  struct Column {
    std::string name;
    const std::vector<Rmse>* rows;
  };
  std::vector<Column> columns;
  for (std::size_t e = 0; e < chosen.size(); ++e) columns.push_back({chosen[e]->name, &results[e]});
  if (!madgwick.empty()) columns.push_back({"pub. madgwick", &pub_madgwick});
  if (!mahony.empty()) columns.push_back({"pub. mahony", &pub_mahony});
  std::size_t width = 8;
  for (const std::string& t : trials) width = std::max(width, t.size());
  const struct {
    const char* title;
    double Rmse::*field;
    bool published;
  } metrics[] = {{"9D total RMSE (deg)", &Rmse::total, true},
                 {"9D heading RMSE (deg)", &Rmse::heading, true},
                 {"9D inclination RMSE (deg)", &Rmse::inclination, true},
                 {"6D inclination RMSE (deg)", &Rmse::inclination_6d, false}};
  fmt::print("BROAD: {} trials in {} (metric: eval/attitude_error.hpp)\n", trials.size(),
             options.broad_dir.string());
  for (const auto& m : metrics) {
    fmt::print("\n{}\n{:<{}}", m.title, "trial", width);
    auto shown = [&](const Column& c) { return m.published || c.name.rfind("pub.", 0) != 0; };
    for (const Column& c : columns)
      if (shown(c)) fmt::print(" {:>13}", c.name);
    fmt::print("\n");
    for (std::size_t t = 0; t <= trials.size(); ++t) {
      fmt::print("{:<{}}", t < trials.size() ? trials[t] : "average", width);
      for (const Column& c : columns) {
        if (!shown(c)) continue;
        fmt::print(" {:>13}",
                   rmse_cell(t < trials.size() ? (*c.rows)[t].*m.field : average(*c.rows, m.field)));
      }
      fmt::print("\n");
    }
  }
  fmt::print("\nEstimators:\n");
  for (const AttitudeEstimator* e : chosen) fmt::print("  {:<11} {}\n", e->name, e->description);
  if (!madgwick.empty() || !mahony.empty())
    fmt::print("  pub. = the dataset authors' published per-trial results (baseline_results/)\n");
}

}  // namespace uavkf::app
