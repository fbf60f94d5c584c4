#include "identify_command.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "identify_config.hpp"
#include "uavkf/io/thrust_stand_csv.hpp"
#include "uavkf/sysid/thrust_stand_fit.hpp"

namespace uavkf::app {
namespace {

using sysid::ParameterEstimate;
using sysid::ThrustStandFit;

// The parameters in print order, named as in the JSON (truth: none, the stand is real).
std::vector<std::pair<std::string, ParameterEstimate>> parameters(const ThrustStandFit& f) {
  std::vector<std::pair<std::string, ParameterEstimate>> p{{"k_T", f.k_thrust}};  // one for the rotors
  p.emplace_back("thrust_offset_N", f.thrust_offset_n);
  p.emplace_back("k_Q_over_efficiency", f.k_power);
  p.emplace_back("power_offset_W", f.power_offset_w);
  p.emplace_back("rotor_speed_per_pwm", f.speed_per_pwm);
  p.emplace_back("rotor_speed_offset_radps", f.speed_offset_radps);
  return p;
}

nlohmann::ordered_json to_json(const ThrustStandFit& f) {
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [name, e] : parameters(f))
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

double soc_at(const FlightLog& log, double t) {
  for (const TruthSample& s : log.truth)
    if (s.t_s >= t) return s.battery_soc;
  return log.truth.back().battery_soc;
}

void identify_battery(const IdentificationConfig& config, const IdentifyOptions& options) {
  const BatteryIdentificationConfig& c = config.battery;
  const FlightLog log = sim::simulate(c.flight);
  std::size_t skipped = 0;
  sysid::Identification id = sysid::identify_battery(log.battery, c.prior, c.options, &skipped);
  const sim::BatteryParams& truth = c.flight.battery;
  const double truths[] = {log.truth.back().battery_soc, truth.r0_ohm, truth.r1_ohm, truth.c1_f,
                           truth.capacity_ah};
  for (std::size_t i = 0; i < id.parameters.size(); ++i) id.parameters[i].truth = truths[i];
  // The SOC error at the stated time after the first sample (the survey's [20] criterion).
  double soc_error = NAN, at = NAN;
  for (const sysid::ConvergenceSample& h : id.history)
    if (h.t_s - id.history.front().t_s >= c.soc_error_at_s) {
      at = h.t_s;
      soc_error = h.estimate[0] - soc_at(log, h.t_s);
      break;
    }
  const nlohmann::ordered_json soc = {
      {"at_s", std::isnan(at) ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(at)},
      {"error", std::isnan(soc_error) ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(soc_error)}};
  nlohmann::ordered_json out = {{"model", id.model},
                                {"method", id.method},
                                {"source", config.source},
                                {"scenario", c.scenario_name},
                                {"samples", log.battery.size()},
                                {"skipped", skipped},
                                {"parameters", to_json(id)},
                                {"soc_error", soc},
                                {"cost_s", id.cost_s}};
  if (!options.output_dir.empty()) {
    std::filesystem::create_directories(options.output_dir);
    nlohmann::ordered_json file = out;
    file["history"] = history_json(id);
    std::ofstream(options.output_dir / "identification.json") << file.dump(1) << "\n";
  }
  if (options.json) {
    fmt::print("{}\n", out.dump(2));
    return;
  }
  fmt::print("battery: {} by {} on {} ({} monitor samples, {} skipped, {:.3f} s)\n", config.source, id.method,
             c.scenario_name, log.battery.size(), skipped, id.cost_s);
  print_table(id);
  if (!std::isnan(soc_error)) fmt::print("  SOC error {:+.2f}% at t = {:.1f} s\n", 100.0 * soc_error, at);
  if (!options.output_dir.empty())
    fmt::print("  written to {}/identification.json\n", options.output_dir.string());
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
    fmt::print("{}\n", out.dump(2));
    return;
  }
  fmt::print("thrust stand: {} ({} rows, {} with the rotors spinning)\n", sweep.source, fit.samples,
             fit.spinning_samples);
  fmt::print("  {:<26} {:>13} {:>11}\n", "parameter", "estimate", "sigma");
  for (const auto& [name, e] : parameters(fit))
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
  const IdentificationConfig config = load_identification_config(options.config);
  if (config.model == "battery") identify_battery(config, options);
}

}  // namespace uavkf::app
