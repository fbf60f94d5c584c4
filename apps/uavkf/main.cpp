// uavkf — the command-line tool. Exit codes: 0 success, 1 runtime error, 2 usage error.
#include <cstdio>
#include <exception>
#include <limits>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "attitude_bench_command.hpp"
#include "demo_cases.hpp"
#include "json_output.hpp"
#include "replay_command.hpp"
#include "simulate_command.hpp"
#include "table.hpp"

namespace {

enum ExitCode : int { kSuccess = 0, kRuntimeError = 1, kUsageError = 2 };

int demo(const uavkf::app::DemoOptions& options, bool json) {
  const auto cases = uavkf::app::run_demo(options);
  if (json) {
    fmt::print("{}\n", uavkf::app::to_json(cases).dump(2));
    return kSuccess;
  }
  for (std::size_t i = 0; i < cases.size(); ++i) {
    if (i > 0) fmt::print("\n");
    uavkf::app::print_table(stdout, cases[i]);
  }
  return kSuccess;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Kalman filtering for unmanned aerial vehicles", "uavkf"};
  app.require_subcommand(1);

  uavkf::app::DemoOptions demo_options;
  bool json = false;
  CLI::App* demo_cmd = app.add_subcommand(
      "demo", "Monte Carlo comparison of the built-in filters on simulated tracking cases");
  demo_cmd->add_option("--runs", demo_options.runs, "Monte Carlo runs per case")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()))
      ->capture_default_str();
  demo_cmd->add_option("--seed", demo_options.seed, "Seed of the simulation")
      ->capture_default_str();
  demo_cmd->add_flag("--json", json, "Print the results as JSON instead of tables");

  uavkf::app::SimulateOptions simulate_options;
  CLI::App* simulate_cmd = app.add_subcommand(
      "simulate", "Fly a scenario file in the quadrotor simulator and write its flight log");
  simulate_cmd->add_option("scenario", simulate_options.scenario, "Scenario file (TOML)")
      ->required();
  simulate_cmd->add_option("-o,--output", simulate_options.output, "Flight-log directory")
      ->capture_default_str();
  bool no_progress = false;
  simulate_cmd->add_flag("--no-progress", no_progress, "No progress bar");

  uavkf::app::AttitudeBenchOptions bench_options;
  CLI::App* bench_cmd = app.add_subcommand(
      "attitude-bench", "Attitude estimators over BROAD trials (9D and 6D), beside the published baselines");
  bench_cmd->add_option("--broad", bench_options.broad_dir, "Folder of BROAD trials (*.hdf5)")
      ->required()
      ->check(CLI::ExistingDirectory);
  bench_cmd->add_option("--estimator", bench_options.estimators, "Estimator (repeatable; default: all)")
      ->check(CLI::IsMember(uavkf::app::attitude_estimator_names()));
  bench_cmd->add_flag("--json", bench_options.json, "Print the results as one JSON object");

  uavkf::app::ReplayOptions replay_options;
  CLI::App* replay_cmd = app.add_subcommand(
      "replay", "The INS over a real log (PX4 ULog file or replay CSV folder): innovation statistics");
  replay_cmd->add_option("log", replay_options.log, "A .ulg file or a PX4 replay CSV folder")
      ->required()
      ->check(CLI::ExistingPath);
  replay_cmd->add_flag("--json", replay_options.json, "Print the results as one JSON object");
  replay_cmd->add_option("--gnss-outage", replay_options.gnss_outages,
                         "Cut GNSS out from START s for DURATION s (repeatable): the drift when it returns");
  bool no_flow = false, no_range = false;
  replay_cmd->add_flag("--no-flow", no_flow, "Do not fuse optical flow");
  replay_cmd->add_flag("--no-range", no_range, "Do not fuse the range finder (and no flow, which needs it)");
  replay_cmd->add_flag("--mag-wind", replay_options.mag_wind,
                       "The 24-state INS: three-axis magnetometer with field states, wind from the multirotor's drag");
  replay_cmd->add_option("--declination", replay_options.declination_deg,
                         "Magnetic declination at the flight, degrees east of true north (default: the log's EKF2_MAG_DECL, else unknown)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kSuccess : kUsageError;  // --help is a ParseError with code 0
  }
  try {
    if (*demo_cmd) return demo(demo_options, json);
    if (*replay_cmd) {
      replay_options.use_flow = !no_flow && !no_range;
      replay_options.use_range = !no_range;
      uavkf::app::replay_command(replay_options);
      return kSuccess;
    }
    if (*bench_cmd) {
      uavkf::app::attitude_bench_command(bench_options);
      return kSuccess;
    }
    if (*simulate_cmd) {
      simulate_options.progress = !no_progress;
      uavkf::app::simulate_command(simulate_options);
      return kSuccess;
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "uavkf: error: {}\n", e.what());
    return kRuntimeError;
  }
  return kSuccess;
}
