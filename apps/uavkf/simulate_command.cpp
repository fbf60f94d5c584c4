#include "simulate_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <optional>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "output_dir.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/control/closed_loop_run.hpp"
#include "uavkf/io/flight_log_csv.hpp"

namespace uavkf::app {
namespace {

void print_bar(double fraction) {
  constexpr int kWidth = 40;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  fmt::print(stderr, "\r  [{:<{}}] {:3.0f}%", std::string(static_cast<std::size_t>(filled), '#'), kWidth,
             100.0 * fraction);
  if (fraction >= 1.0) fmt::print(stderr, "\n");
  std::fflush(stderr);
}

// DIR/control.csv: the closed loop at the truth rate (docs/data_formats.md).
void write_control_csv(const std::filesystem::path& file, const std::vector<sim::ControlSample>& record) {
  std::ofstream out(file);
  out << "t_s,ref_p_n_x,ref_p_n_y,ref_p_n_z,fed_p_n_x,fed_p_n_y,fed_p_n_z,fed_v_n_x,fed_v_n_y,fed_v_n_z,"
         "cmd_0,cmd_1,cmd_2,cmd_3\n";
  for (const sim::ControlSample& r : record) {
    out << fmt::format("{:.17g}", r.t_s);
    for (const Vec<3>* v : {&r.reference.p_n, &r.fed_p_n, &r.fed_v_n})
      for (int i = 0; i < 3; ++i) out << fmt::format(",{:.17g}", (*v)(i));
    for (int i = 0; i < 4; ++i) out << fmt::format(",{:.17g}", r.command_radps(i));
    out << '\n';
  }
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
}

}  // namespace

void simulate_command(const SimulateOptions& options) {
  const scenario::Scenario s = scenario::load_scenario(options.scenario);
  // The simulator's refusals and a diverged flight name the scenario file; a flight it would
  // refuse is refused before anything is printed or written.
  const auto named = [&](const std::exception& e) {
    return std::runtime_error(options.scenario.string() + ": " + e.what());
  };
  try {
    sim::check_flyable(s.config);
  } catch (const std::invalid_argument& e) {
    throw named(e);
  }
  check_output_dir(options.output);
  const bool bar = options.progress && ::isatty(STDERR_FILENO);
  fmt::print("simulating {} ({:g} s, seed {})\n", s.name, s.config.duration_s, s.config.seed);
  const std::function<void(double)> progress = bar ? print_bar : std::function<void(double)>{};
  const auto start = std::chrono::steady_clock::now();
  std::optional<control::ClosedLoopRun> run;
  FlightLog log;
  try {
    if (s.control) run = control::fly_closed_loop(s.config, *s.control, progress);
    log = run ? std::move(run->log) : sim::simulate(s.config, progress);
  } catch (const std::invalid_argument& e) {
    throw named(e);
  } catch (const sim::FlightDiverged& e) {
    throw named(e);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log.source = "simulation: " + options.scenario.string();
  io::write_flight_log(options.output, log);
  if (run) write_control_csv(options.output / "control.csv", run->record);

  double path_m = 0.0, top_speed = 0.0;
  for (std::size_t k = 1; k < log.truth.size(); ++k) {
    path_m += (log.truth[k].p_n - log.truth[k - 1].p_n).norm();
    top_speed = std::max(top_speed, log.truth[k].v_n.norm());
  }
  const auto& last = log.truth.back();
  fmt::print("  simulated {:.1f} s in {:.2f} s wall ({:.0f}x real time)\n", s.config.duration_s, wall_s,
             s.config.duration_s / wall_s);
  fmt::print("  flown {:.1f} m, top speed {:.2f} m/s, final position N {:.2f} E {:.2f} D {:.2f} m\n", path_m,
             top_speed, last.p_n.x(), last.p_n.y(), last.p_n.z());
  fmt::print(
      "  samples: truth {}, imu {}, gnss {}, baro {}, mag {}, range {}, flow {}, uwb {}, "
      "battery {}, motors {}\n",
      log.truth.size(), log.imu.size(), log.gnss.size(), log.baro.size(), log.mag.size(), log.range.size(),
      log.flow.size(), log.uwb.size(), log.battery.size(), log.motors.size());
  double wind_peak = 0.0;
  for (const TruthSample& t : log.truth) wind_peak = std::max(wind_peak, t.wind_n.norm());
  fmt::print("  wind up to {:.1f} m/s; battery {:.0f}% -> {:.0f}% state of charge, {:.1f} V at the end\n",
             wind_peak, 100.0 * log.truth.front().battery_soc, 100.0 * last.battery_soc,
             log.battery.empty() ? 0.0 : log.battery.back().voltage_v);
  fmt::print("  faults: {} sensor, {} actuator\n", s.config.sensor_faults.size(),
             s.config.actuator_faults.size());
  if (run) {
    const control::ClosedLoopOptions& o = *s.control;
    const control::ClosedLoopMetrics& m = run->metrics;
    fmt::print("  closed loop: {} on the {}{}{}; the controller's model {:.2f} kg, inertia x{:.2f}\n",
               control::to_string(o.law), control::to_string(o.feedback),
               o.wind_feed_forward ? ", wind feed-forward" : "", o.fault_tolerant ? ", fault-tolerant" : "",
               o.model ? o.model->mass_kg : s.config.vehicle.mass_kg,
               o.model ? o.model->inertia_kgm2.x() / s.config.vehicle.inertia_kgm2.x() : 1.0);
    fmt::print(
        "  tracking from {:.1f} s: RMSE {:.3f} m, peak {:.3f} m; effort {:.1f} rad/s RMS, command "
        "variation {:.2f} rad/s; the fed state's position RMSE {:.3f} m, attitude {:.2f} deg\n",
        o.score_from_s, m.tracking_rmse_m, m.peak_error_m, m.control_effort_radps, m.command_variation_radps,
        m.estimate_rmse_m, m.estimate_attitude_rmse_deg);
    if (o.wind_feed_forward) fmt::print("  wind estimate RMSE {:.2f} m/s\n", m.wind_rmse_mps);
    if (o.fault_tolerant)
      fmt::print("  {} rotor alarms; {}\n", run->rotor_alarms.size(),
                 std::isfinite(m.reallocated_at_s)
                     ? fmt::format("re-allocated at {:.2f} s", m.reallocated_at_s)
                     : std::string("not re-allocated"));
  }
  fmt::print("  written to {}/{} (format: docs/data_formats.md)\n", options.output.string(),
             run ? " with control.csv" : "");
}

}  // namespace uavkf::app
