#include "identify_command.hpp"

#include <cstdio>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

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

}  // namespace

void identify_command(const IdentifyOptions& options) {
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

}  // namespace uavkf::app
