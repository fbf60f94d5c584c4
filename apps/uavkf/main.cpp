// uavkf — the command-line tool. Exit codes: 0 success, 1 runtime error, 2 usage error.
#include <cstdio>
#include <exception>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "attitude_bench_command.hpp"
#include "compare_command.hpp"
#include "demo_suite.hpp"
#include "identify_command.hpp"
#include "output_dir.hpp"
#include "replay_command.hpp"
#include "report_command.hpp"
#include "simulate_command.hpp"

namespace {

enum ExitCode : int { kSuccess = 0, kRuntimeError = 1, kUsageError = 2 };

// The main job: the built-in demo suite (suites/demo.toml, compiled in), its comparison
// printed and its report written.
void demo(uavkf::app::CampaignOptions options, int seeds) {
  uavkf::app::Suite suite = uavkf::app::parse_suite(uavkf::app::kDemoSuite, "suites/demo.toml", ".");
  if (seeds > 0) suite.seeds = seeds;
  uavkf::app::check_output_dir(options.output_dir);
  const uavkf::app::CampaignResult result = uavkf::app::run_campaign(suite, options);
  uavkf::app::print_comparison(stdout, result);
  std::fflush(stdout);
  fmt::print("\nResults in {} (results.json, results.csv, runs/, traces/).\n", options.output_dir.string());
  std::fflush(stdout);
  uavkf::app::report_command({options.output_dir, {}});  // prints where the report is
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Kalman filtering for unmanned aerial vehicles", "uavkf"};
  app.require_subcommand(1);

  bool no_progress = false;
  uavkf::app::CampaignOptions demo_options{.output_dir = "uavkf-demo"};
  CLI::App* demo_cmd = app.add_subcommand(
      "demo",
      "A short comparison of every estimator on simulated data: the table printed, the report written");
  demo_cmd->add_option("-o,--output", demo_options.output_dir, "Results and report folder")
      ->capture_default_str();
  demo_cmd->add_option("--threads", demo_options.threads, "Worker threads (default: all cores)")
      ->check(CLI::Range(1, 256));
  demo_cmd->add_flag("--no-progress", no_progress, "No progress bar");
  int demo_seeds = 0;
  demo_cmd->add_option("--seeds", demo_seeds, "Seeds per estimator instead of the suite's 4 (fewer: quicker)")
      ->check(CLI::Range(1, 100));

  uavkf::app::CompareOptions compare_options;
  compare_options.campaign.output_dir = "uavkf-compare";
  CLI::App* compare_cmd = app.add_subcommand(
      "compare", "Run a comparison suite (scenarios x estimators x seeds) and print the comparison");
  compare_cmd->add_option("suite", compare_options.suite, "Suite file (TOML; suites/ has the shipped ones)")
      ->required()
      ->check(CLI::ExistingFile);
  compare_cmd
      ->add_option("-o,--output", compare_options.campaign.output_dir,
                   "Results folder (a campaign there is resumed)")
      ->capture_default_str();
  compare_cmd
      ->add_option("--threads", compare_options.campaign.threads, "Worker threads (default: all cores)")
      ->check(CLI::Range(1, 256));
  compare_cmd->add_flag("--no-progress", no_progress, "No progress bar");

  uavkf::app::ReportOptions report_options;
  CLI::App* report_cmd =
      app.add_subcommand("report", "Write the HTML report (plots) of a comparison's results");
  report_cmd->add_option("dir", report_options.results_dir, "The folder `uavkf compare` wrote")
      ->required()
      ->check(CLI::ExistingDirectory);
  report_cmd->add_option("-o,--output", report_options.output, "The HTML file (default: DIR/report.html)");

  uavkf::app::SimulateOptions simulate_options;
  CLI::App* simulate_cmd = app.add_subcommand(
      "simulate",
      "Fly a scenario file in the quadrotor simulator and write its flight log (closed-loop with a "
      "[control] table: also control.csv and the tracking figures)");
  simulate_cmd->add_option("scenario", simulate_options.scenario, "Scenario file (TOML)")->required();
  simulate_cmd->add_option("-o,--output", simulate_options.output, "Flight-log directory")
      ->capture_default_str();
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
  replay_cmd->add_flag(
      "--mag-wind", replay_options.mag_wind,
      "The 24-state INS: three-axis magnetometer with field states, wind from the multirotor's drag");
  replay_cmd->add_flag("--smooth", replay_options.smooth,
                       "Also smooth the track (fixed-interval RTS) and compare it with the filtered one");
  CLI::Option* fdi_flag =
      replay_cmd->add_flag("--fdi", replay_options.fdi,
                           "Run the residual tests (chi2, window-chi2, GLR, CUSUM, SPRT) on every sensor's "
                           "innovations and list their detections");
  replay_cmd
      ->add_option("--fdi-false-alarms-per-hour", replay_options.fdi_false_alarms_per_hour,
                   "The tests' false-alarm rate, per test and sensor, that their thresholds are set from")
      ->check(CLI::PositiveNumber)
      ->needs(fdi_flag);
  replay_cmd
      ->add_option("--fault-exclusion", replay_options.fault_response,
                   "Online fault handling in the INS: a CUSUM per sensor channel (1 false alarm per hour); "
                   "a channel that alarms is excluded (exclude) or fused with its R scaled (scale-noise, "
                   "Hajiyev & Soken) until it is healthy again; the intervals are listed")
      ->check(CLI::IsMember({"exclude", "scale-noise"}));
  replay_cmd->add_option("--declination", replay_options.declination_deg,
                         "Magnetic declination at the flight, degrees east of true north (default: the log's "
                         "EKF2_MAG_DECL, else unknown)");

  uavkf::app::IdentifyOptions identify_options;
  CLI::App* identify_cmd = app.add_subcommand(
      "identify",
      "System identification: a model's parameters with their sigma from a config (docs/sysid.md), or the "
      "rotor coefficients of a thrust-stand sweep");
  identify_cmd->add_option("config", identify_options.config, "An identification config (identify/*.toml)")
      ->check(CLI::ExistingFile);
  CLI::Option* thrust_stand_opt = identify_cmd
                                      ->add_option("--thrust-stand", identify_options.thrust_stand,
                                                   "A thrust-stand CSV (docs/data_formats.md)")
                                      ->check(CLI::ExistingFile);
  CLI::Option* output_opt =
      identify_cmd->add_option("-o,--output", identify_options.output_dir,
                               "Also write DIR/identification.json (the estimates over time)");
  identify_cmd->get_option("config")->excludes(thrust_stand_opt);
  identify_cmd
      ->add_option("--monte-carlo", identify_options.monte_carlo,
                   "Fly N seeds: each parameter's error statistics and the coverage of its 95% interval")
      ->check(CLI::Range(1, 100000))
      ->excludes(thrust_stand_opt)
      ->excludes(output_opt);
  identify_cmd->add_option("--threads", identify_options.threads, "Flights at once (--monte-carlo)")
      ->check(CLI::Range(1, 256));
  identify_cmd->add_flag("--json", identify_options.json, "Print the results as one JSON object");
  identify_cmd->add_option("--method", identify_options.method,
                           "Another of the model's methods than the config's (e.g. rls, output_error)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kSuccess : kUsageError;  // --help is a ParseError with code 0
  }
  try {
    if (*demo_cmd) {
      demo_options.progress = !no_progress;
      demo(demo_options, demo_seeds);
      return kSuccess;
    }
    if (*compare_cmd) {
      compare_options.campaign.progress = !no_progress;
      uavkf::app::compare_command(compare_options);
      return kSuccess;
    }
    if (*report_cmd) {
      uavkf::app::report_command(report_options);  // prints where the report is
      return kSuccess;
    }
    if (*replay_cmd) {
      replay_options.use_flow = !no_flow && !no_range;
      replay_options.use_range = !no_range;
      uavkf::app::replay_command(replay_options);
      return kSuccess;
    }
    if (*identify_cmd) {
      if (identify_options.config.empty() && identify_options.thrust_stand.empty()) {
        fmt::print(stderr, "uavkf identify: give a config (identify/*.toml) or --thrust-stand FILE.csv\n");
        return kUsageError;
      }
      uavkf::app::identify_command(identify_options);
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
