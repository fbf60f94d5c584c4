#include "identify_command.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "json_text.hpp"
#include "progress_bar.hpp"
#include "scenario/identification_run.hpp"
#include "uavkf/io/thrust_stand_csv.hpp"
#include "uavkf/sysid/thrust_stand_fit.hpp"

namespace uavkf::app {
namespace {

using scenario::IdentificationConfig;

using sysid::ThrustStandFit;

nlohmann::ordered_json to_json(const ThrustStandFit& f) {
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [name, e] : sysid::named_parameters(f))  // truth: none, the stand is real
    params[name] = {{"estimate", e.estimate}, {"sigma", e.sigma}, {"truth", nullptr}};
  return params;
}

nlohmann::ordered_json to_json(const sysid::Identification& id) {
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const sysid::IdentifiedParameter& p : id.parameters)
    params[p.name] = {
        {"estimate", p.estimate},
        {"sigma", p.sigma},
        {"truth", p.truth ? nlohmann::ordered_json(*p.truth) : nlohmann::ordered_json(nullptr)}};
  return params;
}

nlohmann::ordered_json history_json(const sysid::Identification& id) {
  nlohmann::ordered_json names = nlohmann::ordered_json::array(), t = nlohmann::ordered_json::array(),
                         est = nlohmann::ordered_json::array(), sig = nlohmann::ordered_json::array();
  for (const sysid::IdentifiedParameter& p : id.parameters) names.push_back(p.name);
  for (const sysid::ConvergenceSample& h : id.history) {
    t.push_back(h.t_s);
    est.push_back(h.estimate);
    sig.push_back(h.sigma);
  }
  return {{"parameters", names}, {"t_s", t}, {"estimate", est}, {"sigma", sig}};
}

void print_table(const sysid::Identification& id) {
  fmt::print("  {:<14} {:>13} {:>11} {:>13} {:>8} {:>6}\n", "parameter", "estimate", "sigma", "truth",
             "error", "/sigma");
  for (const sysid::IdentifiedParameter& p : id.parameters) {
    fmt::print("  {:<14} {:>13.5g} {:>11.3g}", p.name + (p.unit.empty() ? "" : " [" + p.unit + "]"),
               p.estimate, p.sigma);
    if (p.truth)
      fmt::print(" {:>13.5g} {:>7.2f}% {:>6.2f}", *p.truth, 100.0 * (p.estimate / *p.truth - 1.0),
                 (p.estimate - *p.truth) / p.sigma);
    fmt::print("\n");
  }
}

nlohmann::ordered_json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

double figure(const scenario::IdentificationRun& r, const std::string& name) {
  const auto f = r.figures.find(name);
  return f == r.figures.end() ? NAN : f->second;
}

// The model's figures as the JSON shows them.
nlohmann::ordered_json figures_json(const scenario::IdentificationRun& r) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  if (r.id.model == "battery")
    j["soc_error"] = {{"at_s", number_or_null(figure(r, "soc_error_at_s"))},
                      {"error", number_or_null(figure(r, "soc_error"))}};
  if (r.figures.contains("tracking_error_max_m"))
    j["tracking_error_max_m"] = figure(r, "tracking_error_max_m");
  return j;
}

void print_figures(const scenario::IdentificationRun& r) {
  if (r.figures.contains("soc_error"))
    fmt::print("  SOC error {:+.2f}% at t = {:.1f} s\n", 100.0 * figure(r, "soc_error"),
               figure(r, "soc_error_at_s"));
}

void identify_one(const IdentificationConfig& config, const IdentifyOptions& options) {
  const scenario::IdentificationRun r = scenario::run_identification(config, config.seed());
  nlohmann::ordered_json out = {
      {"model", r.id.model},  {"method", r.id.method}, {"source", config.source},    {"seed", config.seed()},
      {"samples", r.samples}, {"skipped", r.skipped},  {"parameters", to_json(r.id)}};
  const nlohmann::ordered_json figures = figures_json(r);  // items() does not extend a temporary's life
  for (const auto& [k, v] : figures.items()) out[k] = v;
  out["cost_s"] = r.id.cost_s;
  if (!options.output_dir.empty()) {
    std::filesystem::create_directories(options.output_dir);
    nlohmann::ordered_json file = out;
    file["history"] = history_json(r.id);
    const std::filesystem::path path = options.output_dir / "identification.json";
    std::ofstream out_file(path);
    out_file << json_text(file, 1) << "\n";
    if (!out_file) throw std::runtime_error(path.string() + ": cannot write");
  }
  if (options.json) {
    fmt::print("{}\n", json_text(out, 2));
    return;
  }
  fmt::print("{}: {} by {} ({} samples, {} refused, {:.3f} s of estimation)\n", r.id.model, config.source,
             r.id.method, r.samples, r.skipped, r.id.cost_s);
  print_table(r.id);
  print_figures(r);
  if (!options.output_dir.empty())
    fmt::print("  written to {}/identification.json\n", options.output_dir.string());
}

// The same identification on `runs` flights (seeds seed, seed + 1, ...): per parameter the mean
// and RMS relative error, the share of runs whose 95% interval (±1.96σ) holds the truth and
// the mean normalised squared error (e/σ)², which is 1 for a consistent estimator.
void identify_monte_carlo(const IdentificationConfig& config, const IdentifyOptions& options) {
  const std::uint64_t first = config.seed();
  std::vector<scenario::IdentificationRun> runs(static_cast<std::size_t>(options.monte_carlo));
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> workers;
  std::mutex failure_mutex;
  std::string failure;
  std::size_t failed_run = runs.size();
  ProgressBar bar(static_cast<int>(runs.size()), true);
  for (int w = 0; w < std::max(1, options.threads); ++w)
    workers.emplace_back([&] {
      for (std::size_t k; (k = next++) < runs.size();) {
        try {
          runs[k] = scenario::run_identification(config, first + k);
          bar.tick(fmt::format("seed {}", first + k));
        } catch (const std::exception& e) {
          // The lowest seed's failure, whatever the threads' order.
          const std::lock_guard lock(failure_mutex);
          if (k < failed_run) {
            failed_run = k;
            failure = "seed " + std::to_string(first + k) + ": " + e.what();
          }
        }
      }
    });
  for (std::thread& w : workers) w.join();
  if (!failure.empty()) throw std::runtime_error(failure);
  const std::vector<sysid::IdentifiedParameter>& names = runs.front().id.parameters;
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  if (!options.json)
    fmt::print("{}: {} by {}, {} runs (seeds {}..{})\n  {:<20} {:>10} {:>10} {:>10} {:>11} {:>9}\n",
               runs.front().id.model, config.source, runs.front().id.method, runs.size(), first,
               first + runs.size() - 1, "parameter", "mean err", "rms err", "max err", "95% cover",
               "(e/s)^2");
  for (std::size_t i = 0; i < names.size(); ++i) {
    double sum = 0.0, sum2 = 0.0, nees = 0.0, worst = 0.0;
    std::size_t covered = 0;
    for (const scenario::IdentificationRun& r : runs) {
      const sysid::IdentifiedParameter& p = r.id.parameters[i];
      const double e = sysid::relative_error(p), z = sysid::normalised_error(p);
      sum += e;
      sum2 += e * e;
      worst = std::max(worst, std::abs(e));
      nees += z * z;
      covered += std::abs(z) <= 1.959964;
    }
    const double n = static_cast<double>(runs.size());
    const double coverage = static_cast<double>(covered) / n;
    params[names[i].name] = {{"mean_relative_error", sum / n},
                             {"rms_relative_error", std::sqrt(sum2 / n)},
                             {"max_abs_relative_error", worst},
                             {"coverage_95", coverage},
                             {"mean_normalised_squared_error", nees / n}};
    if (!options.json)
      fmt::print("  {:<20} {:>9.2f}% {:>9.2f}% {:>9.2f}% {:>10.0f}% {:>9.2f}\n", names[i].name,
                 100.0 * sum / n, 100.0 * std::sqrt(sum2 / n), 100.0 * worst, 100.0 * coverage, nees / n);
  }
  if (options.json)
    fmt::print(
        "{}\n",
        json_text(
            nlohmann::ordered_json{
                {"model", runs.front().id.model},
                {"method", runs.front().id.method},
                {"source", config.source},
                {"monte_carlo", {{"runs", runs.size()}, {"first_seed", first}, {"parameters", params}}}},
            2));
}

void identify_thrust_stand(const IdentifyOptions& options) {
  const ThrustStandSweep sweep = io::read_thrust_stand_csv(options.thrust_stand);
  const std::span<const ThrustStandSample> rows(sweep.samples);
  const ThrustStandFit fit = sysid::fit_thrust_stand(rows);
  // The rising and the falling half: two sweeps of one vehicle (none when it only rises).
  const auto [up, down] = sysid::split_at_peak_pwm(rows);
  const bool halves = up.size() > 2 && down.size() > 2;
  const ThrustStandFit rising = halves ? sysid::fit_thrust_stand(up) : ThrustStandFit{};
  const ThrustStandFit falling = halves ? sysid::fit_thrust_stand(down) : ThrustStandFit{};
  const double spread =
      std::abs(rising.k_thrust.estimate - falling.k_thrust.estimate) / fit.k_thrust.estimate;
  if (options.json) {
    const nlohmann::ordered_json out = {
        {"source", sweep.source},
        {"samples", fit.samples},
        {"parameters", to_json(fit)},
        {"thrust_residual_rms_N", fit.thrust_residual_rms_n},
        {"halves",
         halves ? nlohmann::ordered_json{{"rising",
                                          {{"samples", rising.samples}, {"parameters", to_json(rising)}}},
                                         {"falling",
                                          {{"samples", falling.samples}, {"parameters", to_json(falling)}}},
                                         {"k_T_relative_difference", spread}}
                : nlohmann::ordered_json(nullptr)}};
    fmt::print("{}\n", json_text(out, 2));
    return;
  }
  fmt::print("thrust stand: {} ({} rows, {} with the rotors spinning)\n", sweep.source, fit.samples,
             fit.spinning_samples);
  fmt::print("  {:<26} {:>13} {:>11}\n", "parameter", "estimate", "sigma");
  for (const auto& [name, e] : sysid::named_parameters(fit))
    fmt::print("  {:<26} {:>13.5g} {:>11.3g}\n", name, e.estimate, e.sigma);
  fmt::print("  thrust residual RMS {:.4f} N\n", fit.thrust_residual_rms_n);
  if (halves)
    fmt::print("  k_T rising half {:.4g}, falling half {:.4g}: {:.1f}% apart\n", rising.k_thrust.estimate,
               falling.k_thrust.estimate, 100.0 * spread);
  else
    fmt::print("  no rising and falling halves of more than two rows each: one sweep, no second estimate\n");
}

}  // namespace

void identify_command(const IdentifyOptions& options) {
  if (!options.thrust_stand.empty()) return identify_thrust_stand(options);
  IdentificationConfig config = scenario::load_identification_config(options.config);
  if (!options.method.empty()) config = scenario::with_method(std::move(config), options.method);
  if (options.monte_carlo > 0)
    identify_monte_carlo(config, options);
  else
    identify_one(config, options);
}

}  // namespace uavkf::app
