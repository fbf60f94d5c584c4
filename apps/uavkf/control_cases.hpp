#pragma once
// The "control" application: the scenario's flight closed by a control law on a feedback
// (control::fly_closed_loop), flown again for every seed and scored against its reference.
// One row per law and feedback, "<law> (<feedback>)" as control::to_string names them
// ("PID (EKF)", "sliding mode (truth)", "LQR (AHRS)"), and rows with " + wind feed-forward" (the wind UKF's
// estimate fed forward) or " + fault-tolerant" (the mixer re-allocated on the
// rotor-effectiveness estimate). A row sets the law, the feedback, the feed-forward and the
// fault tolerance on top of the scenario's [control] table (the controller's model of the
// vehicle, score_from_s; without one the defaults: no model error, scored from 2 s).
//   RMSE     the tracking RMSE, |p_true − p_ref| at the truth rate from score_from_s (m);
//   NEES/NIS none (a controller has no covariance);
//   ns/step  the closed loop's wall time (simulator, estimator, controller) per physics step;
//   extra    tracking_rmse_m, estimate_rmse_m, estimate_velocity_rmse_mps,
//            estimate_attitude_rmse_deg (the fed state against the truth: 0 on the truth),
//            control_effort_radps, command_variation_radps (RMS over the runs);
//            peak_error_m (mean over the runs); diverged (the share of flights whose state
//            went non-finite: a result, not the campaign's end; their other figures are NaN);
//            feed-forward rows wind_rmse_mps (RMS); fault-tolerant rows reallocated_at_s (mean
//            over the flights that re-allocated); on a flight with an actuator fault every row
//            tracking_rmse_before_m, _during_m, _after_m (RMS), the tracking RMSE before, inside
//            and after the flight's first actuator fault's window (NaN where a part is empty: a
//            fault to the end has no after).
// The trace (first seed): the reference, the true and the fed position (north, east, down).
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "campaign.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::app {

std::vector<EstimatorInfo> control_estimators();

/// Whether a row runs on a flight by default: the plain rows always, the feed-forward rows in
/// wind (a mean wind, turbulence or a gust), the fault-tolerant rows where a rotor loses
/// effectiveness.
bool control_row_applies(const sim::SimulationConfig& flight, const std::string& row);

/// The extra figures that are averaged over the runs (the others are RMS'd).
const std::set<std::string>& control_mean_extras();

/// The figures `uavkf compare` prints under the table: (key, column header).
const std::vector<std::pair<std::string, std::string>>& control_table_extras();

}  // namespace uavkf::app
