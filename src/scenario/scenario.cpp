#include "scenario/scenario.hpp"

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <set>
#include <sstream>
#include <vector>

#include <toml++/toml.h>

#include "scenario/toml_table.hpp"
#include "uavkf/io/input_file.hpp"

namespace uavkf::scenario {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using Table = TomlTable<ScenarioError>;

// The preset picks the airframe and its battery.
void vehicle(Table t, sim::SimulationConfig& c) {
  const std::string preset = t.text("preset", "quad450", {"quad450", "crazyflie21"});
  const bool cf = preset == "crazyflie21";
  c.vehicle = cf ? sim::crazyflie_2_1() : sim::quadrotor_450mm();
  c.battery = cf ? sim::battery_crazyflie_2_1() : sim::battery_450mm();
  c.vehicle.mass_kg = t.positive("mass_kg", c.vehicle.mass_kg);
  t.finish();
}

void battery(Table t, sim::BatteryParams& b) {
  b.cells = static_cast<int>(t.integer("cells", b.cells, 1.0, 24.0));
  b.capacity_ah = t.positive("capacity_ah", b.capacity_ah);
  b.initial_soc = t.number("initial_soc", b.initial_soc, 0.0, 1.0);
  b.r0_ohm = t.positive("r0_ohm", b.r0_ohm);
  b.r1_ohm = t.positive("r1_ohm", b.r1_ohm);
  b.c1_f = t.positive("c1_f", b.c1_f);
  b.avionics_current_a = t.number("avionics_current_a", b.avionics_current_a, 0.0);
  b.monitor.rate_hz = t.positive("monitor_rate_hz", b.monitor.rate_hz);
  b.monitor.voltage_sigma_v = t.number("voltage_sigma_v", b.monitor.voltage_sigma_v, 0.0);
  b.monitor.current_sigma_a = t.number("current_sigma_a", b.monitor.current_sigma_a, 0.0);
  b.monitor.current_bias_a = t.number("current_bias_a", b.monitor.current_bias_a);
  t.finish();
}

// A periodic reference's peak acceleration must be one a multirotor can follow (5 g): a
// circle of 5 m in a nanosecond would otherwise fly, the controller saturated, and score.
constexpr double kMaxReferenceAccelMps2 = 50.0;

void flyable(Table& t, const std::string& key, double peak_accel_mps2) {
  if (!(peak_accel_mps2 <= kMaxReferenceAccelMps2))
    t.fail(t.get(key), key,
           (std::ostringstream{} << peak_accel_mps2 << " m/s^2 of reference acceleration, more than the "
                                 << kMaxReferenceAccelMps2 << " m/s^2 a multirotor can follow")
               .str());
}

sim::Trajectory trajectory(Table t) {
  const std::string kind = t.text("kind", "hover", {"hover", "step", "circle", "figure_eight", "waypoints"});
  sim::Trajectory out;
  if (kind == "hover") {
    out = sim::Hover{t.vec3("position_n", Vec<3>{0, 0, -2}), t.number("yaw_deg", 0.0) * kDeg};
  } else if (kind == "step") {
    out = sim::Step{t.vec3("from_n", Vec<3>{0, 0, -2}), t.vec3("to_n", Vec<3>{2, 0, -2}),
                    t.number("t_step_s", 1.0, 0.0)};
  } else if (kind == "circle") {
    const sim::Circle c{t.vec3("center_n", Vec<3>{0, 0, -2}), t.positive("radius_m", 2.0),
                        t.positive("period_s", 10.0), t.boolean("face_forward", false)};
    flyable(t, "period_s", c.radius_m * std::pow(2.0 * std::numbers::pi / c.period_s, 2));
    out = c;
  } else if (kind == "figure_eight") {
    const sim::FigureEight f{
        t.vec3("center_n", Vec<3>{0, 0, -2}), t.positive("size_m", 3.0),
        t.positive("period_s", 12.0),         t.number("vertical_amplitude_m", 0.0, 0.0),
        t.positive("vertical_period_s", 7.0), t.number("yaw_amplitude_deg", 0.0, 0.0, 180.0) * kDeg,
        t.positive("yaw_period_s", 5.0)};
    // Its lateral lobe runs at twice the along-track frequency.
    flyable(t, "period_s", f.size_m * std::pow(4.0 * std::numbers::pi / f.period_s, 2));
    out = f;
  } else {
    sim::Waypoints w;
    const toml::node* n = t.get("points_n");
    const toml::array* a = n ? n->as_array() : nullptr;
    if (!a || a->empty()) t.fail(n, "points_n", "expected an array of [x, y, z] points");
    for (const toml::node& p : *a) w.points_n.push_back(t.vec3_of(&p, "points_n"));
    w.speed_mps = t.positive("speed_mps", 2.0);
    out = w;
  }
  t.finish();
  return out;
}

// imu_units: the inertial units a gyro, accel or mag fault may name (`unit`, 0 by default).
sim::SensorFault sensor_fault(Table t, int imu_units) {
  static const std::pair<const char*, sim::SensorChannel> kChannels[] = {
      {"gyro", sim::SensorChannel::Gyro}, {"accel", sim::SensorChannel::Accel},
      {"gnss", sim::SensorChannel::Gnss}, {"baro", sim::SensorChannel::Baro},
      {"mag", sim::SensorChannel::Mag},   {"range", sim::SensorChannel::Range},
      {"flow", sim::SensorChannel::Flow}, {"uwb", sim::SensorChannel::Uwb}};
  static const std::pair<const char*, sim::SensorFaultKind> kKinds[] = {
      {"dropout", sim::SensorFaultKind::Dropout},
      {"stuck", sim::SensorFaultKind::Stuck},
      {"bias_step", sim::SensorFaultKind::BiasStep},
      {"drift", sim::SensorFaultKind::Drift},
      {"noise_increase", sim::SensorFaultKind::NoiseIncrease},
      {"spike", sim::SensorFaultKind::Spike}};
  sim::SensorFault f;
  const std::string channel =
      t.text("sensor", "", {"gyro", "accel", "gnss", "baro", "mag", "range", "flow", "uwb"});
  const std::string kind =
      t.text("kind", "", {"dropout", "stuck", "bias_step", "drift", "noise_increase", "spike"});
  if (channel.empty()) t.fail(nullptr, "sensor", "missing");
  if (kind.empty()) t.fail(nullptr, "kind", "missing");
  for (const auto& [n, c] : kChannels)
    if (channel == n) f.channel = c;
  for (const auto& [n, k] : kKinds)
    if (kind == n) f.kind = k;
  f.start_s = t.number("start_s", 0.0, 0.0);
  f.end_s = t.number("end_s", 1e300, 0.0);
  if (!(f.end_s > f.start_s)) t.fail(t.get("end_s"), "end_s", "must be after start_s");
  if (const toml::node* n = t.get("magnitude")) {
    if (n->is_array()) {
      f.magnitude = t.vec3_of(n, "magnitude");
    } else if (auto d = n->value<double>(); d && std::isfinite(*d)) {
      f.magnitude = Vec<3>::Constant(*d);
    } else {
      t.fail(n, "magnitude", "expected a finite number or an array of 3 finite numbers");
    }
  }
  f.probability = t.number("probability", 1.0, 0.0, 1.0);
  if (const toml::node* n = t.get("unit"); n && !sim::is_inertial(f.channel))
    t.fail(n, "unit", "only a gyro, accel or mag fault hits one inertial unit");
  f.unit = static_cast<int>(t.integer("unit", 0, 0.0, imu_units - 1.0));  // [imu] units
  t.finish();
  return f;
}

sim::ActuatorFault actuator_fault(Table t) {
  sim::ActuatorFault f;
  f.rotor = static_cast<int>(t.integer("rotor", 0, 0.0, 3.0));
  f.start_s = t.number("start_s", 0.0, 0.0);
  f.end_s = t.number("end_s", 1e300, 0.0);
  if (!(f.end_s > f.start_s)) t.fail(t.get("end_s"), "end_s", "must be after start_s");
  f.effectiveness = t.number("effectiveness", 1.0, 0.0, 1.0);
  f.stuck = t.boolean("stuck", false);
  t.finish();
  return f;
}

// The names of a list of enumerators (their to_string), and the one named.
template <class Enum, std::size_t N>
Enum named(Table& t, const std::string& key, const Enum (&all)[N], Enum fallback) {
  std::vector<std::string> names;
  for (const Enum e : all) names.push_back(control::to_string(e));
  const std::string name = t.text(key, control::to_string(fallback), names);
  for (const Enum e : all)
    if (control::to_string(e) == name) return e;
  return fallback;
}

// [control]: the law, the feedback, the feed-forward and fault tolerance, and the
// controller's model of the vehicle as scales of the simulated one (after [vehicle] and [mag]).
control::ClosedLoopOptions closed_loop(Table t, const sim::SimulationConfig& c) {
  control::ClosedLoopOptions o = closed_loop_defaults(c);
  o.law = named(t, "law", kControlLaws, o.law);
  o.feedback = named(t, "feedback", kFeedbackSources, o.feedback);
  o.wind_feed_forward = t.boolean("wind_feed_forward", o.wind_feed_forward);
  o.fault_tolerant = t.boolean("fault_tolerant", o.fault_tolerant);
  o.model->mass_kg *= t.positive("model_mass_scale", 1.0);
  o.model->inertia_kgm2 *= t.positive("model_inertia_scale", 1.0);
  o.score_from_s = t.number("score_from_s", o.score_from_s, 0.0);
  if (!(o.score_from_s < c.duration_s))
    t.fail(t.get("score_from_s"), "score_from_s", "must be before the flight's end (duration_s)");
  t.finish();
  return o;
}

}  // namespace

control::ClosedLoopOptions closed_loop_defaults(const sim::SimulationConfig& config) {
  control::ClosedLoopOptions o;
  o.model = config.vehicle;
  o.ins.ins.declination_rad = config.mag.declination_rad;  // known, as PX4 knows it from its tables
  return o;
}

Scenario parse_scenario(const std::string& text, const std::string& source) {
  const toml::table root = parse_toml<ScenarioError>(text, source);
  Table t(root, "", source);
  Scenario s;
  s.name = std::filesystem::path(source).stem().string();
  sim::SimulationConfig& c = s.config;
  c.duration_s = t.positive("duration_s", c.duration_s);
  c.seed = static_cast<std::uint64_t>(t.integer("seed", 1, 0.0, 9.0e15));
  c.physics_rate_hz = t.positive("physics_rate_hz", c.physics_rate_hz);
  c.truth_rate_hz = t.positive("truth_rate_hz", c.truth_rate_hz);
  vehicle(t.sub("vehicle"), c);
  battery(t.sub("battery"), c.battery);
  c.trajectory = trajectory(t.sub("trajectory"));
  c.initial.p_n = sim::reference_at(c.trajectory, 0.0).p_n;  // start on the reference
  {
    Table w = t.sub("wind");
    c.wind.mean_n_mps = w.vec3("mean_n", c.wind.mean_n_mps);
    // Dryden intensity as MIL-F-8785C gives it: the wind speed at 20 ft, or a named level.
    const std::string level = w.text("turbulence", "none", {"none", "light", "moderate", "severe"});
    const double by_level = level == "light"      ? 7.7
                            : level == "moderate" ? 15.4
                            : level == "severe"   ? 23.1
                                                  : 0.0;
    if (w.get("turbulence") && w.get("turbulence_w20_mps"))
      w.fail(w.get("turbulence_w20_mps"), "turbulence_w20_mps",
             "give either turbulence or turbulence_w20_mps");
    c.wind.turbulence.wind_speed_20ft_mps = w.number("turbulence_w20_mps", by_level, 0.0, 50.0);
    each_table(
        w, "gusts",
        [&](Table g) {
          c.wind.gusts.push_back({g.number("start_s", 0.0, 0.0), g.positive("duration_s", 1.0),
                                  g.vec3("amplitude_n", Vec<3>::Zero())});
          g.finish();
        },
        source);
    w.finish();
  }
  {
    Table i = t.sub("imu");
    c.imu.rate_hz = i.positive("rate_hz", c.imu.rate_hz);
    c.imu_units = static_cast<int>(i.integer("units", c.imu_units, 1.0, sim::kMaxImuUnits));
    c.imu.gyro.noise_density = i.number("gyro_noise_density", c.imu.gyro.noise_density, 0.0);
    c.imu.gyro.bias_random_walk = i.number("gyro_bias_random_walk", c.imu.gyro.bias_random_walk, 0.0);
    c.imu.gyro.turn_on_bias_sigma = i.number("gyro_turn_on_bias", c.imu.gyro.turn_on_bias_sigma, 0.0);
    c.imu.accel.noise_density = i.number("accel_noise_density", c.imu.accel.noise_density, 0.0);
    c.imu.accel.bias_random_walk = i.number("accel_bias_random_walk", c.imu.accel.bias_random_walk, 0.0);
    c.imu.accel.turn_on_bias_sigma = i.number("accel_turn_on_bias", c.imu.accel.turn_on_bias_sigma, 0.0);
    // Per-axis scale-factor errors and misalignments: `calibrated = true` removes them (a bench
    // calibration), else the preset's (sim::mems_imu()).
    if (i.boolean("calibrated", false))
      for (sim::InertialSensorParams* s : {&c.imu.gyro, &c.imu.accel}) {
        s->scale_factor.setZero();
        s->misalignment_rad.setZero();
      }
    i.finish();
  }
  {
    Table g = t.sub("gnss");
    c.gnss.rate_hz = g.positive("rate_hz", c.gnss.rate_hz);
    c.gnss.latency_s = g.number("latency_s", c.gnss.latency_s, 0.0, 2.0);
    c.gnss.horizontal_sigma_m = g.number("horizontal_sigma_m", c.gnss.horizontal_sigma_m, 0.0);
    c.gnss.vertical_sigma_m = g.number("vertical_sigma_m", c.gnss.vertical_sigma_m, 0.0);
    c.gnss.velocity_sigma_mps = g.number("velocity_sigma_mps", c.gnss.velocity_sigma_mps, 0.0);
    c.gnss.multipath_probability = g.number("multipath_probability", c.gnss.multipath_probability, 0.0, 1.0);
    c.gnss.multipath_sigma_m = g.number("multipath_sigma_m", c.gnss.multipath_sigma_m, 0.0);
    g.finish();
  }
  {
    Table b = t.sub("baro");
    c.baro.rate_hz = b.positive("rate_hz", c.baro.rate_hz);
    c.baro.latency_s = b.number("latency_s", c.baro.latency_s, 0.0, 2.0);
    c.baro.noise_sigma_m = b.number("noise_sigma_m", c.baro.noise_sigma_m, 0.0);
    c.baro.bias_random_walk_mps = b.number("bias_random_walk_mps", c.baro.bias_random_walk_mps, 0.0);
    b.finish();
  }
  {
    Table m = t.sub("mag");
    c.mag.rate_hz = m.positive("rate_hz", c.mag.rate_hz);
    c.mag.latency_s = m.number("latency_s", c.mag.latency_s, 0.0, 2.0);
    c.mag.field_strength_gauss = m.positive("field_strength_gauss", c.mag.field_strength_gauss);
    c.mag.inclination_rad = m.number("inclination_deg", c.mag.inclination_rad / kDeg, -90, 90) * kDeg;
    c.mag.declination_rad = m.number("declination_deg", c.mag.declination_rad / kDeg, -180, 180) * kDeg;
    c.mag.hard_iron_gauss = m.vec3("hard_iron_gauss", c.mag.hard_iron_gauss);
    c.mag.noise_sigma_gauss = m.number("noise_sigma_gauss", c.mag.noise_sigma_gauss, 0.0);
    each_table(
        m, "disturbances",
        [&](Table d) {
          c.mag.disturbances.push_back(
              {d.vec3("position_n", Vec<3>::Zero()), d.vec3("moment_n_am2", Vec<3>::Zero())});
          d.finish();
        },
        source);
    m.finish();
  }
  {
    Table r = t.sub("range");
    c.range.enabled = r.boolean("enabled", c.range.enabled);
    c.range.rate_hz = r.positive("rate_hz", c.range.rate_hz);
    c.range.latency_s = r.number("latency_s", c.range.latency_s, 0.0, 2.0);
    c.range.min_range_m = r.number("min_range_m", c.range.min_range_m, 0.0);
    c.range.max_range_m = r.positive("max_range_m", c.range.max_range_m);
    if (!(c.range.max_range_m > c.range.min_range_m))
      r.fail(r.get("max_range_m"), "max_range_m", "must be above min_range_m");
    c.range.max_tilt_rad = r.number("max_tilt_deg", c.range.max_tilt_rad / kDeg, 0.0, 89.0) * kDeg;
    c.range.noise_sigma_m = r.number("noise_sigma_m", c.range.noise_sigma_m, 0.0);
    c.range.dropout_probability = r.number("dropout_probability", c.range.dropout_probability, 0.0, 1.0);
    c.range.ground_z_n_m = r.number("ground_z_n_m", c.range.ground_z_n_m);
    r.finish();
  }
  {
    Table f = t.sub("flow");
    c.flow.enabled = f.boolean("enabled", c.flow.enabled);
    c.flow.rate_hz = f.positive("rate_hz", c.flow.rate_hz);
    c.flow.latency_s = f.number("latency_s", c.flow.latency_s, 0.0, 2.0);
    c.flow.flow_noise_radps = f.number("flow_noise_radps", c.flow.flow_noise_radps, 0.0);
    c.flow.min_distance_m = f.number("min_distance_m", c.flow.min_distance_m, 0.0);
    c.flow.max_distance_m = f.positive("max_distance_m", c.flow.max_distance_m);
    if (!(c.flow.max_distance_m > c.flow.min_distance_m))
      f.fail(f.get("max_distance_m"), "max_distance_m", "must be above min_distance_m");
    c.flow.ground_z_n_m = c.range.ground_z_n_m;  // one ground for both downward sensors
    f.finish();
  }
  {
    Table u = t.sub("uwb");
    c.uwb.enabled = u.boolean("enabled", c.uwb.enabled);
    c.uwb.rate_hz = u.positive("rate_hz", c.uwb.rate_hz);
    c.uwb.latency_s = u.number("latency_s", c.uwb.latency_s, 0.0, 2.0);
    c.uwb.noise_sigma_m = u.number("noise_sigma_m", c.uwb.noise_sigma_m, 0.0);
    c.uwb.nlos_probability = u.number("nlos_probability", c.uwb.nlos_probability, 0.0, 1.0);
    c.uwb.nlos_bias_mean_m = u.positive("nlos_bias_mean_m", c.uwb.nlos_bias_mean_m);
    int index = 0;
    each_table(
        u, "anchors",
        [&](Table a) {
          const int id = static_cast<int>(a.integer("id", index, 0.0, 1e6));
          for (const UwbAnchor& other : c.uwb.anchors)
            if (other.id == id)
              a.fail(a.get("id"), "id", "anchor id " + std::to_string(id) + " is used twice");
          c.uwb.anchors.push_back({id, a.vec3("position_n", Vec<3>::Zero())});
          ++index;
          a.finish();
        },
        source);
    if (c.uwb.enabled && c.uwb.anchors.empty())
      u.fail(u.get("enabled"), "enabled", "UWB needs at least one [[uwb.anchors]]");
    u.finish();
  }
  each_table(
      t, "faults", [&](Table f) { c.sensor_faults.push_back(sensor_fault(std::move(f), c.imu_units)); },
      source);
  each_table(
      t, "actuator_faults", [&](Table f) { c.actuator_faults.push_back(actuator_fault(std::move(f))); },
      source);
  if (t.get("control")) s.control = closed_loop(t.sub("control"), c);
  t.finish();
  return s;
}

Scenario load_scenario(const std::filesystem::path& file) {
  std::string text;
  try {
    text = io::read_text_file(file);  // a regular file (not a directory, FIFO or device), at most 8 MiB
  } catch (const io::FormatError& e) {
    throw ScenarioError(e.what());
  }
  return parse_scenario(text, file.string());
}

}  // namespace uavkf::scenario
