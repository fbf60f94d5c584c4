#pragma once
// Comparison suites: which scenarios, estimators and seeds a campaign runs, in TOML (toml++).
// Strict like the scenario files: an unknown key, a wrong type or value is a SuiteError
// "FILE:LINE: key: reason". The schema is in docs/data_formats.md; suites/ has the shipped ones.
//
//   name = "survey"          seeds = 20
//   [[scenario]]
//   name = "outliers"        application = "tracking"     condition = "outliers"
//   case = "outliers"        # tracking: constant-velocity, range-bearing, outliers,
//                            #   wrong-noise, data-loss, model-mismatch, parameter-uncertainty
//   flight = "../scenarios/gnss_outage.toml"  # attitude, ins: a simulated flight (relative to the
//                            #   suite), or the scenario itself inline: [scenario.flight] ...
//   identify = "../identify/fixed_wing.toml"  # identification: an identification config
//                            #   (relative to the suite), or inline: [scenario.identify] ...
//   duration_s = 30          # optional: the flight's duration instead of the scenario's
//   estimators = ["KF", "Huber-KF"]  # optional: default, all of the application's
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace uavkf::app {

class SuiteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a scenario tests, the survey's comparison features.
inline const std::vector<std::string>& suite_conditions() {
  static const std::vector<std::string> c = {"nominal",     "outliers",  "model-error",
                                             "noise-error", "data-loss", "faults"};
  return c;
}

struct ScenarioSpec {
  std::string name;
  std::string application;  ///< "tracking", "attitude", "ins", "altitude", "identification"
  std::string condition = "nominal";
  std::string tracking_case;                 ///< tracking only
  std::string flight_text;                   ///< attitude and ins: the flight's scenario (TOML)
  std::string flight_source;                 ///< its file, or "SUITE: scenario NAME" when inline
  std::optional<double> duration_s;          ///< replaces the flight's duration
  std::string identification_text;           ///< identification: the config (TOML)
  std::string identification_model;          ///< its model ("battery", "quadrotor", "fixed_wing")
  std::string identification_source;         ///< its file, or "SUITE: scenario NAME: identify" when inline
  std::filesystem::path identification_dir;  ///< where its flight's scenario path is relative to
  std::string identification_inputs;         ///< the config and its flight's scenario, for the fingerprint
  std::vector<std::string> estimators;       ///< resolved: never empty after parsing
  /// The settings a run depends on, so a resumed campaign redoes runs whose scenario changed.
  std::string fingerprint() const;
};

struct Suite {
  std::string name;
  int seeds = 10;
  std::vector<ScenarioSpec> scenarios;
};

Suite load_suite(const std::filesystem::path& file);

/// The same from TOML text; `source` names it in messages, `base_dir` resolves flight paths.
Suite parse_suite(const std::string& text, const std::string& source, const std::filesystem::path& base_dir);

/// A name as a file name: lower case, runs of other characters as one '-'.
std::string slug(const std::string& name);

}  // namespace uavkf::app
