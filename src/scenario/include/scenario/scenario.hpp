#pragma once
// Scenario files: a simulated flight described in TOML (vehicle, trajectory, wind, sensors,
// faults, duration, seed), read with toml++. Strict: an unknown key, a value of the wrong type
// or out of range is a ScenarioError "FILE:LINE: key: reason". The schema is in
// docs/data_formats.md; scenarios/ has examples. (An internal library of the tool and the
// tests, so the installed uavkf has no TOML dependency.)
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "uavkf/control/closed_loop_run.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::scenario {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Scenario {
  std::string name;  ///< the file's stem
  sim::SimulationConfig config;
  /// A [control] table: the flight is closed by this law on this feedback
  /// (control::fly_closed_loop); none: the simulator's cascaded PID on the truth.
  std::optional<control::ClosedLoopOptions> control;
};

/// Every control law and feedback, in the order of the [control] table's names and the
/// campaign's rows (named as control::to_string: "PID", "LQR", "sliding mode"; "truth", "EKF",
/// "UKF", "AHRS").
inline constexpr control::ControlLaw kControlLaws[] = {
    control::ControlLaw::CascadedPid, control::ControlLaw::Lqr, control::ControlLaw::SlidingMode};
inline constexpr control::FeedbackSource kFeedbackSources[] = {
    control::FeedbackSource::Truth, control::FeedbackSource::InsEkf, control::FeedbackSource::InsUkf,
    control::FeedbackSource::Ahrs};

/// What an empty [control] table gives on a flight: the library's defaults, the controller's
/// model the vehicle itself, the INS told the place's magnetic declination.
control::ClosedLoopOptions closed_loop_defaults(const sim::SimulationConfig& config);

Scenario load_scenario(const std::filesystem::path& file);

/// The same from TOML text; `source` names it in messages.
Scenario parse_scenario(const std::string& text, const std::string& source);

}  // namespace uavkf::scenario
