#pragma once
// A comparison campaign: every scenario of a suite × its estimators × the suite's seeds, one
// run each. A run returns its metrics and, for the first seed, a trace for the report's
// plots. Runs are independent (each simulates its own data from its seed), so they run on a
// pool of threads, and each is written to DIR/runs/ as soon as it ends: an interrupted
// campaign resumes where it stopped (a run whose file exists for the same scenario settings
// is not redone; the tool that made it is part of the settings, so a rebuilt tool redoes
// everything). The files are described in docs/compare.md.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "suite.hpp"
#include "uavkf/eval/estimator_family.hpp"
#include "uavkf/eval/run_consistency.hpp"

namespace uavkf::app {

/// What one run measured. NaN where an estimator has no such figure (a complementary filter
/// has no covariance, hence no NEES).
struct RunMetrics {
  double rmse = NAN;         ///< the application's accuracy figure (ApplicationInfo::rmse_label)
  double nees = NAN;         ///< mean NEES over the run's steps
  double nees_inside = NAN;  ///< fraction of steps whose NEES is inside chi2(nees_dof)'s 95% interval
  double nis = NAN;          ///< mean NIS over the updates
  double ns_per_step = NAN;  ///< wall time of the estimator per step (filter loop only)
  int steps = 0;
  int rejected = 0;                     ///< updates gated out or refused
  int covariance_failures = 0;          ///< scored steps whose covariance was not positive definite
  std::map<std::string, double> extra;  ///< further RMSEs, e.g. "velocity_rmse_mps"
};

/// A run's NEES and NIS figures (nees, nees_inside, nis, covariance_failures) from its score.
void record_consistency(const eval::RunConsistency& score, RunMetrics& metrics);

/// The per-step series of one run, for the plots: a few components of the truth and the
/// estimate with the estimate's σ (NaN without a covariance), NEES and NIS per step.
struct Trace {
  std::vector<std::string> components;  ///< e.g. "north (m)"
  std::vector<double> t_s;
  std::vector<std::vector<double>> truth, estimate, sigma;  ///< [component][step]
  std::vector<double> nees, nis;                            ///< [step]; NaN where none
  /// The measurements, for a tracking run (so another implementation can be checked on
  /// exactly these data, as the Python tests do): [step][row], NaN rows where lost.
  std::vector<std::vector<double>> measurements;
  /// The reference the truth should follow, for a control run: [component][step].
  std::vector<std::vector<double>> reference;
};

struct RunOutput {
  RunMetrics metrics;
  std::optional<Trace> trace;
};

/// One estimator of an application.
struct EstimatorInfo {
  std::string name;
  eval::EstimatorFamily family;
  std::function<RunOutput(const ScenarioSpec&, std::uint64_t seed, bool with_trace)> run;
};

struct ApplicationInfo {
  std::string name;  ///< "tracking", "attitude", "ins"
  std::string description;
  std::string rmse_label;  ///< what RunMetrics::rmse is, with its unit
  int nees_dof, nis_dof;   ///< the dimensions NEES and NIS are of (their expected means)
  std::vector<EstimatorInfo> estimators;
  /// The extra figures that are means over the runs (rates, probabilities); the others are
  /// RMS over the runs, like the RMSE.
  std::set<std::string> mean_extras = {};
  /// The extra figures `uavkf compare` prints in a second table, in this order, as (key,
  /// column header); empty: the mean_extras but the ROC points, headed by their keys.
  std::vector<std::pair<std::string, std::string>> table_extras = {};
};

/// The applications the campaign knows; throws std::invalid_argument for an unknown one.
const std::vector<ApplicationInfo>& applications();
const ApplicationInfo& application(const std::string& name);

struct CampaignOptions {
  std::filesystem::path output_dir = "uavkf-compare";
  int threads = 0;  ///< 0: the machine's hardware threads
  bool progress = true;
};

/// Aggregates of one scenario × estimator over its seeds.
struct EstimatorSummary {
  std::string estimator;
  eval::EstimatorFamily family;
  int seeds = 0;
  double rmse = NAN;         ///< √(mean of the runs' RMSE²)
  double nees = NAN;         ///< mean over runs and steps (the state dimension for a consistent filter)
  double nees_inside = NAN;  ///< mean fraction of steps inside the per-step 95% interval (0.95 if consistent)
  double nis = NAN;
  double ns_per_step = NAN;  ///< median over runs
  int rejected = 0;
  int covariance_failures = 0;          ///< summed over runs: > 0 is a diverged filter
  std::map<std::string, double> extra;  ///< √(mean of the runs' squares), like rmse, or the
                                        ///< mean for ApplicationInfo::mean_extras
};

struct ScenarioSummary {
  ScenarioSpec spec;
  const ApplicationInfo* app = nullptr;
  std::vector<EstimatorSummary> estimators;
};

struct CampaignResult {
  std::string suite;
  int runs_done = 0, runs_reused = 0;
  std::vector<ScenarioSummary> scenarios;
};

/// Runs (or resumes) the campaign and writes DIR/results.json, DIR/results.csv, DIR/runs.csv
/// beside the per-run files and traces.
CampaignResult run_campaign(const Suite& suite, const CampaignOptions& options);

/// The JSON written as DIR/results.json.
nlohmann::ordered_json to_json(const CampaignResult& result);

}  // namespace uavkf::app
