#include "identify_config.hpp"

#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "scenario/scenario.hpp"
#include "scenario/toml_table.hpp"

namespace uavkf::app {
namespace {

using Table = scenario::TomlTable<scenario::ScenarioError>;

sysid::LogNormalPrior log_normal(Table& t, const std::string& key, const std::string& sigma_key,
                                 sysid::LogNormalPrior fallback) {
  return {t.positive(key, fallback.median), t.positive(sigma_key, fallback.log_sigma)};
}

void battery(Table& top, const std::filesystem::path& file, BatteryIdentificationConfig& c) {
  const std::string method =
      top.text("method", "adaptive_ukf", {"coulomb_counting", "ekf", "adaptive_ekf", "ukf", "adaptive_ukf"});
  c.options.method = method == "coulomb_counting" ? sysid::BatteryMethod::CoulombCounting
                     : method.ends_with("ukf")    ? sysid::BatteryMethod::Ukf
                                                  : sysid::BatteryMethod::Ekf;
  c.options.adaptive_noise = method.starts_with("adaptive");
  c.soc_error_at_s = top.number("soc_error_at_s", c.soc_error_at_s, 0.0);
  const toml::node* scenario_node = top.get("scenario");
  if (!scenario_node || !scenario_node->is_string())
    top.fail(scenario_node, "scenario", "expected the flight's scenario file (a path relative to this file)");
  c.scenario_name = *scenario_node->value<std::string>();
  // Relative to the config, so the shipped configs run from any directory.
  const std::filesystem::path flight = file.parent_path() / c.scenario_name;
  if (!std::filesystem::is_regular_file(flight))
    top.fail(scenario_node, "scenario", "'" + flight.string() + "' is not a readable file");
  c.flight = scenario::load_scenario(flight).config;

  sysid::TheveninPrior& p = c.prior;
  p.cells = c.flight.battery.cells;  // what the pack is: known, not estimated
  p.ocv = c.flight.battery.ocv;
  Table t = top.sub("prior");
  p.soc = t.number("soc", p.soc, 0.0, 1.0);
  p.soc_sigma = t.positive("soc_sigma", p.soc_sigma);
  p.v1_sigma_v = t.positive("v1_sigma_v", p.v1_sigma_v);
  p.capacity_ah = log_normal(t, "capacity_ah", "capacity_log_sigma", {c.flight.battery.capacity_ah, 0.15});
  p.r0_ohm = log_normal(t, "r0_ohm", "r0_log_sigma", p.r0_ohm);
  p.r1_ohm = log_normal(t, "r1_ohm", "r1_log_sigma", p.r1_ohm);
  p.tau1_s = log_normal(t, "tau1_s", "tau1_log_sigma", p.tau1_s);
  p.voltage_sigma_v = t.positive("voltage_sigma_v", p.voltage_sigma_v);
  p.current_sigma_a = t.number("current_sigma_a", p.current_sigma_a, 0.0);
  p.parameter_random_walk = t.number("parameter_random_walk", p.parameter_random_walk, 0.0);
  t.finish();
}

}  // namespace

IdentificationConfig load_identification_config(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw scenario::ScenarioError(file.string() + ": cannot open identification config");
  std::stringstream text;
  text << in.rdbuf();
  IdentificationConfig c;
  c.source = file.string();
  toml::table root;
  try {
    root = toml::parse(text.str(), c.source);
  } catch (const toml::parse_error& e) {
    throw scenario::ScenarioError(c.source + ":" + std::to_string(e.source().begin.line) + ": " +
                                  std::string(e.description()));
  }
  Table top(root, "", c.source);
  c.model = top.text("model", "", {"battery"});
  if (c.model.empty()) top.fail(nullptr, "model", "missing: which model to identify (battery)");
  if (c.model == "battery") battery(top, file, c.battery);
  top.finish();
  return c;
}

}  // namespace uavkf::app
