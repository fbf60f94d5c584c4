#include "simulate_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <fmt/format.h>

#include "scenario/scenario.hpp"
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

}  // namespace

void simulate_command(const SimulateOptions& options) {
  const scenario::Scenario s = scenario::load_scenario(options.scenario);
  const bool bar = options.progress && ::isatty(STDERR_FILENO);
  fmt::print("simulating {} ({:.0f} s, seed {})\n", s.name, s.config.duration_s, s.config.seed);
  const auto start = std::chrono::steady_clock::now();
  FlightLog log = sim::simulate(s.config, bar ? print_bar : std::function<void(double)>{});
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  log.source = "simulation: " + options.scenario.string();
  io::write_flight_log(options.output, log);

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
  fmt::print("  written to {}/ (format: docs/data_formats.md)\n", options.output.string());
}

}  // namespace uavkf::app
