#include "scenario/identification_config.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "scenario/scenario.hpp"
#include "scenario/simulated_quadrotor.hpp"
#include "scenario/toml_table.hpp"
#include "uavkf/io/input_file.hpp"

namespace uavkf::scenario {
namespace {

using Table = TomlTable<ScenarioError>;

sysid::LogNormalPrior log_normal(Table& t, const std::string& key, const std::string& sigma_key,
                                 sysid::LogNormalPrior fallback) {
  return {t.positive(key, fallback.median), t.positive(sigma_key, fallback.log_sigma)};
}

// The flight: `scenario`, a path relative to the config (so the shipped configs run from any
// directory).
sim::SimulationConfig flight_of(Table& top, const std::filesystem::path& base_dir, std::string& name) {
  const toml::node* node = top.get("scenario");
  if (!node || !node->is_string())
    top.fail(node, "scenario", "expected the flight's scenario file (a path relative to this file)");
  name = *node->value<std::string>();
  const std::filesystem::path flight = base_dir / name;
  try {
    io::check_regular_file(flight);
  } catch (const io::FormatError& e) {
    top.fail(node, "scenario", e.what());  // "PATH: no such file", "PATH: not a regular file (a FIFO)", ...
  }
  return load_scenario(flight).config;
}

void quadrotor(Table& top, const std::filesystem::path& base_dir, QuadrotorIdentificationConfig& c) {
  c.flight = flight_of(top, base_dir, c.scenario_name);
  // What the estimator's model assumes of the flight (sysid/quadrotor_identification.hpp).
  const sim::SimulationConfig& sc = c.flight;
  const auto require = [&](bool ok, const std::string& why) {
    if (!ok) top.fail(top.get("scenario"), "scenario", why);
  };
  require(sc.truth_rate_hz == sc.physics_rate_hz,
          "truth_rate_hz must equal physics_rate_hz: the estimator needs every command the motors followed");
  require(
      sc.wind.mean_n_mps.isZero() && sc.wind.turbulence.wind_speed_20ft_mps == 0.0 && sc.wind.gusts.empty(),
      "the flight must be in still air: the estimator's drag is against the air and it has no wind state");
  require(sc.imu.accel.scale_factor.isZero() && sc.imu.accel.misalignment_rad.isZero() &&
              sc.imu.gyro.scale_factor.isZero() && sc.imu.gyro.misalignment_rad.isZero(),
          "[imu] calibrated = true: the estimator has no scale-factor or misalignment states");
  const sim::SimulationConfig& f = c.flight;
  c.knowns = quadrotor_knowns(f);
  c.noise.voltage_sigma_v = f.battery.monitor.voltage_sigma_v;
  c.noise.current_sigma_a = f.battery.monitor.current_sigma_a;
  Table t = top.sub("prior");
  sysid::QuadrotorPrior& p = c.prior;
  p.mass_kg = log_normal(t, "mass_kg", "mass_log_sigma", p.mass_kg);
  p.thrust_coefficient =
      log_normal(t, "thrust_coefficient", "thrust_coefficient_log_sigma", p.thrust_coefficient);
  p.torque_coefficient =
      log_normal(t, "torque_coefficient", "torque_coefficient_log_sigma", p.torque_coefficient);
  p.drag_xy_nspm = log_normal(t, "drag_xy_nspm", "drag_xy_relative_sigma", p.drag_xy_nspm);
  p.drag_z_nspm = log_normal(t, "drag_z_nspm", "drag_z_log_sigma", p.drag_z_nspm);
  p.rotor_drag_nspmrad =
      log_normal(t, "rotor_drag_nspmrad", "rotor_drag_relative_sigma", p.rotor_drag_nspmrad);
  p.inertia_x_kgm2 = log_normal(t, "inertia_x_kgm2", "inertia_x_log_sigma", p.inertia_x_kgm2);
  p.inertia_y_kgm2 = log_normal(t, "inertia_y_kgm2", "inertia_y_log_sigma", p.inertia_y_kgm2);
  p.inertia_z_kgm2 = log_normal(t, "inertia_z_kgm2", "inertia_z_log_sigma", p.inertia_z_kgm2);
  p.motor_time_constant_s =
      log_normal(t, "motor_time_constant_s", "motor_time_constant_log_sigma", p.motor_time_constant_s);
  t.finish();
}

constexpr double kDeg = 3.14159265358979323846 / 180.0;

void fixed_wing(Table& top, FixedWingIdentificationConfig& c) {
  sim::ShortPeriodFlightParams& f = c.flight;
  {
    Table a = top.sub("aircraft");
    a.text("preset", "aerosonde", {"aerosonde"});  // the one preset (models/short_period.hpp)
    f.aircraft = aerosonde_short_period();
    a.finish();
  }
  {
    Table t = top.sub("flight");
    f.duration_s = t.positive("duration_s", f.duration_s);
    f.sample_rate_hz = t.positive("sample_rate_hz", f.sample_rate_hz);
    f.physics_rate_hz = t.positive("physics_rate_hz", f.physics_rate_hz);
    f.turbulence.wind_speed_20ft_mps = t.number("turbulence_w20_mps", 0.0, 0.0, 50.0);
    f.altitude_m = t.positive("altitude_m", f.altitude_m);
    f.seed = static_cast<std::uint64_t>(t.integer("seed", 1, 0.0, 9e15));
    t.finish();
  }
  {
    Table n = top.sub("noise");
    f.noise.alpha_sigma_rad = n.positive("alpha_sigma_deg", f.noise.alpha_sigma_rad / kDeg) * kDeg;
    f.noise.q_sigma_radps = n.positive("q_sigma_dps", f.noise.q_sigma_radps / kDeg) * kDeg;
    f.noise.a_z_sigma_mps2 = n.positive("a_z_sigma_mps2", f.noise.a_z_sigma_mps2);
    n.finish();
  }
  {
    Table p = top.sub("prior");
    c.guess_fraction = p.positive("guess_fraction", c.guess_fraction);
    c.relative_sigma = p.positive("relative_sigma", c.relative_sigma);
    p.finish();
  }
  // [[manoeuvres]]: 3-2-1-1s, doublets and steps of the elevator.
  const toml::node* m = top.get("manoeuvres");
  if (!m) top.fail(m, "manoeuvres", "missing: the elevator inputs ([[manoeuvres]] tables)");
  const toml::array* list = m->as_array();
  if (!list || list->empty()) top.fail(m, "manoeuvres", "expected an array of [[manoeuvres]] tables");
  for (std::size_t i = 0; i < list->size(); ++i) {
    const toml::table* e = (*list)[i].as_table();
    if (!e) top.fail(&(*list)[i], "manoeuvres", "expected a table");
    Table t(*e, "manoeuvres[" + std::to_string(i) + "]", top.source_name());
    const std::string input = t.text("input", "3211", {"3211", "doublet", "step"});
    sim::ElevatorManoeuvre em;
    em.input = input == "3211"      ? sim::ElevatorInput::ThreeTwoOneOne
               : input == "doublet" ? sim::ElevatorInput::Doublet
                                    : sim::ElevatorInput::Step;
    em.start_s = t.number("start_s", em.start_s, 0.0);
    em.pulse_width_s = t.positive("pulse_width_s", em.pulse_width_s);
    em.amplitude_rad = t.number("amplitude_deg", em.amplitude_rad / kDeg, -30.0, 30.0) * kDeg;
    t.finish();
    f.manoeuvres.push_back(em);
  }
}

void battery(Table& top, const std::filesystem::path& base_dir, BatteryIdentificationConfig& c,
             const std::string& method) {
  c.soc_error_at_s = top.number("soc_error_at_s", c.soc_error_at_s, 0.0);
  // The RTS pass over the whole flight (offline: the SOC at every time given every sample).
  c.options.smooth = top.boolean("smooth", false);
  if (c.options.smooth && method == "coulomb_counting")
    top.fail(top.get("smooth"), "smooth", "coulomb counting has no filter to smooth");
  c.flight = flight_of(top, base_dir, c.scenario_name);

  sysid::TheveninPrior& p = c.prior;
  p.cells = c.flight.battery.cells;  // what the pack is: known, not estimated
  p.ocv = c.flight.battery.ocv;
  Table t = top.sub("prior");
  p.soc = t.number("soc", p.soc, 0.0, 1.0);
  p.soc_sigma = t.positive("soc_sigma", p.soc_sigma);
  p.v1_sigma_v = t.positive("v1_sigma_v", p.v1_sigma_v);
  // The rated capacity must be stated: a default would be the simulated pack's, the truth.
  if (!t.get("capacity_ah")) t.fail(nullptr, "capacity_ah", "missing: the pack's rated capacity (Ah)");
  p.capacity_ah = log_normal(t, "capacity_ah", "capacity_log_sigma", p.capacity_ah);
  p.r0_ohm = log_normal(t, "r0_ohm", "r0_log_sigma", p.r0_ohm);
  p.r1_ohm = log_normal(t, "r1_ohm", "r1_log_sigma", p.r1_ohm);
  p.tau1_s = log_normal(t, "tau1_s", "tau1_log_sigma", p.tau1_s);
  p.voltage_sigma_v = t.positive("voltage_sigma_v", p.voltage_sigma_v);
  p.current_sigma_a = t.number("current_sigma_a", p.current_sigma_a, 0.0);
  p.parameter_random_walk = t.number("parameter_random_walk", p.parameter_random_walk, 0.0);
  t.finish();
}

}  // namespace

std::uint64_t IdentificationConfig::seed() const {
  if (model == "battery") return battery.flight.seed;
  if (model == "fixed_wing") return fixed_wing.flight.seed;
  return quadrotor.flight.seed;
}

const std::vector<std::string>& identification_methods(const std::string& model) {
  static const std::vector<std::string> battery = {"coulomb_counting", "ekf", "adaptive_ekf", "ukf",
                                                   "adaptive_ukf"};
  static const std::vector<std::string> quadrotor = {"ekf", "iekf", "ukf"};
  static const std::vector<std::string> fixed_wing = {"ekf", "iekf", "ukf", "output_error", "rls"};
  if (model == "battery") return battery;
  if (model == "quadrotor") return quadrotor;
  if (model == "fixed_wing") return fixed_wing;
  throw std::invalid_argument("no identification model '" + model + "'");
}

IdentificationConfig with_method(IdentificationConfig c, const std::string& method) {
  const std::vector<std::string>& methods = identification_methods(c.model);
  if (std::find(methods.begin(), methods.end(), method) == methods.end())
    throw std::invalid_argument("the " + c.model + " model has no method '" + method + "'");
  c.method = method;
  c.battery.options.method = method == "coulomb_counting" ? sysid::BatteryMethod::CoulombCounting
                             : method.ends_with("ukf")    ? sysid::BatteryMethod::Ukf
                                                          : sysid::BatteryMethod::Ekf;
  c.battery.options.adaptive_noise = method.starts_with("adaptive");
  if (method == "coulomb_counting") c.battery.options.smooth = false;  // it has no filter to smooth
  c.quadrotor.options.method = method == "ukf"    ? sysid::QuadrotorMethod::Ukf
                               : method == "iekf" ? sysid::QuadrotorMethod::Iekf
                                                  : sysid::QuadrotorMethod::Ekf;
  return c;
}

IdentificationConfig parse_identification_config(const std::string& text, const std::string& source,
                                                 const std::filesystem::path& base_dir) {
  IdentificationConfig c;
  c.source = source;
  const toml::table root = parse_toml<ScenarioError>(text, source);
  Table top(root, "", source);
  static const std::vector<std::string> models = {"battery", "quadrotor", "fixed_wing"};
  c.model = top.text("model", "", models);
  if (c.model.empty())
    top.fail(nullptr, "model", "missing: which model to identify (battery, quadrotor, fixed_wing)");
  const std::vector<std::string>& methods = identification_methods(c.model);
  const std::string method = top.text("method", c.model == "battery" ? "adaptive_ukf" : "ekf", methods);
  if (c.model == "battery") battery(top, base_dir, c.battery, method);
  if (c.model == "quadrotor") quadrotor(top, base_dir, c.quadrotor);
  if (c.model == "fixed_wing") fixed_wing(top, c.fixed_wing);
  top.finish();
  return with_method(std::move(c), method);
}

IdentificationConfig load_identification_config(const std::filesystem::path& file) {
  std::string text;
  try {
    text = io::read_text_file(file);  // a regular file (not a directory, FIFO or device), at most 8 MiB
  } catch (const io::FormatError& e) {
    throw ScenarioError(e.what());
  }
  return parse_identification_config(text, file.string(), file.parent_path());
}

}  // namespace uavkf::scenario
