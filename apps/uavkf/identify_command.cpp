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

#include "identify_config.hpp"
#include "scenario/simulated_quadrotor.hpp"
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

nlohmann::ordered_json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

// One identification on the flight simulated with `seed`: the estimates with their truths,
// what the data were, and the model's own figures.
struct Run {
  sysid::Identification id;
  std::size_t samples = 0, skipped = 0;
  nlohmann::ordered_json extra = nlohmann::ordered_json::object();
};

Run run_battery(const BatteryIdentificationConfig& c, std::uint64_t seed) {
  sim::SimulationConfig flight = c.flight;
  flight.seed = seed;
  const FlightLog log = sim::simulate(flight);
  Run r;
  r.samples = log.battery.size();
  r.id = sysid::identify_battery(log.battery, c.prior, c.options, &r.skipped);
  const sim::BatteryParams& truth = flight.battery;
  const double truths[] = {log.truth.back().battery_soc, truth.r0_ohm, truth.r1_ohm, truth.c1_f,
                           truth.capacity_ah};
  for (std::size_t i = 0; i < r.id.parameters.size(); ++i) r.id.parameters[i].truth = truths[i];
  // The SOC error at the stated time after the first sample (the survey's [20] criterion).
  double soc_error = NAN, at = NAN;
  for (const sysid::ConvergenceSample& h : r.id.history)
    if (h.t_s - r.id.history.front().t_s >= c.soc_error_at_s) {
      at = h.t_s;
      soc_error = h.estimate[0] - soc_at(log, h.t_s);
      break;
    }
  r.extra["soc_error"] = {{"at_s", number_or_null(at)}, {"error", number_or_null(soc_error)}};
  return r;
}

Run run_quadrotor(const QuadrotorIdentificationConfig& c, std::uint64_t seed) {
  sim::SimulationConfig flight = c.flight;
  flight.seed = seed;
  const FlightLog log = sim::simulate(flight);
  // An excitation that the controller cannot fly loses the vehicle (it falls, at tens of
  // m/s): whatever the estimator then finds is not of this flight.
  double tracking_error = 0.0;
  for (const TruthSample& s : log.truth)
    tracking_error =
        std::max(tracking_error, (s.p_n - sim::reference_at(flight.trajectory, s.t_s).p_n).norm());
  if (tracking_error > 5.0)
    throw std::runtime_error(fmt::format(
        "seed {}: the flight leaves its reference by {:.0f} m: the controller cannot fly this excitation "
        "(make the trajectory gentler)",
        seed, tracking_error));
  Run r;
  r.samples = log.imu.size();
  r.extra["tracking_error_max_m"] = tracking_error;
  r.id = sysid::identify_quadrotor(log, c.knowns, c.prior, c.noise, c.options, &r.skipped);
  const auto truths = scenario::quadrotor_truth(flight.vehicle);
  for (std::size_t i = 0; i < r.id.parameters.size(); ++i) r.id.parameters[i].truth = truths[i];
  return r;
}

// The filters know the sensors' noise and the turbulence's intensity and scale at the flight's
// altitude (sim/wind.hpp), as a flight-test engineer knows the sensors and the day's air.
Run run_fixed_wing(const FixedWingIdentificationConfig& c, std::uint64_t seed) {
  sim::ShortPeriodFlightParams flight = c.flight;
  flight.seed = seed;
  const sim::ShortPeriodFlight record = sim::simulate_short_period(flight);
  const ShortPeriodDerivatives& truth = flight.aircraft.derivatives;
  const ShortPeriodDerivatives guess{c.guess_fraction * truth.C_L_alpha, c.guess_fraction * truth.C_L_delta_e,
                                     c.guess_fraction * truth.C_m_alpha, c.guess_fraction * truth.C_m_q,
                                     c.guess_fraction * truth.C_m_delta_e};
  const ShortPeriodGeometry& g = flight.aircraft.geometry;
  Run r;
  r.samples = record.measured.size();
  if (c.method == "output_error") {
    sysid::OutputErrorOptions o;
    o.noise = flight.noise;
    r.id = sysid::identify_short_period_output_error(record.measured, g, guess, o, truth);
    return r;
  }
  const sim::DrydenScales scales = sim::dryden_scales(flight.turbulence, flight.altitude_m);
  sysid::ShortPeriodFilterOptions o;
  o.noise = flight.noise;
  o.gust_sigma_mps = scales.sigma_mps.z();
  o.gust_length_m = scales.length_m.z();
  o.iterations = c.method == "iekf" ? 2 : 1;
  const sysid::ShortPeriodPrior prior = sysid::relative_prior(guess, c.relative_sigma);
  r.id = c.method == "ukf" ? sysid::identify_short_period_ukf(record.measured, g, prior, o, truth)
                           : sysid::identify_short_period_ekf(record.measured, g, prior, o, truth);
  return r;
}

Run run_once(const IdentificationConfig& config, std::uint64_t seed) {
  if (config.model == "battery") return run_battery(config.battery, seed);
  if (config.model == "fixed_wing") return run_fixed_wing(config.fixed_wing, seed);
  return run_quadrotor(config.quadrotor, seed);
}

std::uint64_t seed_of(const IdentificationConfig& config) {
  if (config.model == "battery") return config.battery.flight.seed;
  if (config.model == "fixed_wing") return config.fixed_wing.flight.seed;
  return config.quadrotor.flight.seed;
}

void print_extra(const nlohmann::ordered_json& extra) {
  if (extra.contains("soc_error") && extra["soc_error"]["error"].is_number())
    fmt::print("  SOC error {:+.2f}% at t = {:.1f} s\n", 100.0 * extra["soc_error"]["error"].get<double>(),
               extra["soc_error"]["at_s"].get<double>());
}

void identify_one(const IdentificationConfig& config, const IdentifyOptions& options) {
  const Run r = run_once(config, seed_of(config));
  nlohmann::ordered_json out = {{"model", r.id.model},        {"method", r.id.method},
                                {"source", config.source},    {"seed", seed_of(config)},
                                {"samples", r.samples},       {"skipped", r.skipped},
                                {"parameters", to_json(r.id)}};
  for (const auto& [k, v] : r.extra.items()) out[k] = v;
  out["cost_s"] = r.id.cost_s;
  if (!options.output_dir.empty()) {
    std::filesystem::create_directories(options.output_dir);
    nlohmann::ordered_json file = out;
    file["history"] = history_json(r.id);
    const std::filesystem::path path = options.output_dir / "identification.json";
    std::ofstream out_file(path);
    out_file << file.dump(1) << "\n";
    if (!out_file) throw std::runtime_error(path.string() + ": cannot write");
  }
  if (options.json) {
    fmt::print("{}\n", out.dump(2));
    return;
  }
  fmt::print("{}: {} by {} ({} samples, {} refused, {:.3f} s of estimation)\n", r.id.model, config.source,
             r.id.method, r.samples, r.skipped, r.id.cost_s);
  print_table(r.id);
  print_extra(r.extra);
  if (!options.output_dir.empty())
    fmt::print("  written to {}/identification.json\n", options.output_dir.string());
}

// The same identification on `runs` flights (seeds seed, seed + 1, ...): per parameter the mean
// and RMS relative error, the share of runs whose 95% interval (±1.96σ) holds the truth and
// the mean normalised squared error (e/σ)², which is 1 for a consistent estimator.
void identify_monte_carlo(const IdentificationConfig& config, const IdentifyOptions& options) {
  const std::uint64_t first = seed_of(config);
  std::vector<Run> runs(static_cast<std::size_t>(options.monte_carlo));
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> workers;
  std::mutex failure_mutex;
  std::string failure;
  std::size_t failed_run = runs.size();
  for (int w = 0; w < std::max(1, options.threads); ++w)
    workers.emplace_back([&] {
      for (std::size_t k; (k = next++) < runs.size();) {
        try {
          runs[k] = run_once(config, first + k);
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
    for (const Run& r : runs) {
      const sysid::IdentifiedParameter& p = r.id.parameters[i];
      const double e = p.estimate / *p.truth - 1.0, z = (p.estimate - *p.truth) / p.sigma;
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
    fmt::print("{}\n",
               nlohmann::ordered_json{
                   {"model", runs.front().id.model},
                   {"method", runs.front().id.method},
                   {"source", config.source},
                   {"monte_carlo", {{"runs", runs.size()}, {"first_seed", first}, {"parameters", params}}}}
                   .dump(2));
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
  if (options.monte_carlo > 0)
    identify_monte_carlo(config, options);
  else
    identify_one(config, options);
}

}  // namespace uavkf::app
