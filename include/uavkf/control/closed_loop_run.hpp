#pragma once
// A closed-loop flight in one call: the simulated vehicle flown by a control law (the cascaded
// PID, the hover LQR, sliding-mode attitude) on a feedback (the truth, the INS EKF/UKF in the
// loop, or the Kalman AHRS's attitude), optionally with the wind UKF's feed-forward and fault-tolerant
// re-allocation, scored against the reference and the truth: what each estimator costs the controller.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "uavkf/control/estimator_feedback.hpp"
#include "uavkf/control/fault_tolerant.hpp"
#include "uavkf/control/hover_lqr.hpp"
#include "uavkf/control/sliding_mode.hpp"
#include "uavkf/control/wind_feed_forward.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::control {

enum class ControlLaw { CascadedPid, Lqr, SlidingMode };
enum class FeedbackSource { Truth, InsEkf, InsUkf, Ahrs };

/// "PID", "LQR", "sliding mode"; "truth", "EKF", "UKF", "AHRS" (the campaign's row names).
std::string to_string(ControlLaw law);
std::string to_string(FeedbackSource feedback);

struct ClosedLoopOptions {
  ControlLaw law = ControlLaw::CascadedPid;
  /// A law from outside (a Python callable's, a user's) in place of `law`, wrapped by the
  /// same feed-forward and fault tolerance; the caller owns it, and it must outlive the call.
  sim::Controller* outside_law = nullptr;
  FeedbackSource feedback = FeedbackSource::Truth;
  bool wind_feed_forward = false;
  bool fault_tolerant = false;
  /// The controller's (and the wind UKF's, the fault estimator's) model of the vehicle; none:
  /// the simulated vehicle itself (no model error).
  std::optional<sim::QuadrotorParams> model;
  HoverLqrWeights lqr;
  SlidingModeGains sliding_mode;
  WindUkfParams wind;
  InsFeedbackParams ins;                     ///< its declination is the AHRS feedback's too
  fdi::RotorEffectivenessNoise rotor_noise;  ///< its per-sample IMU σ are replaced by the simulated IMU's
  fdi::RotorIsolationOptions isolation;
  /// Scoring starts here (s): the INS's first seconds of convergence are the estimator's, not
  /// the controller's, business; the same for every row.
  double score_from_s = 2.0;
};

struct ClosedLoopMetrics {
  double tracking_rmse_m = 0.0;  ///< RMS of |p_true − p_ref| over the scored samples
  double peak_error_m = 0.0;     ///< max of |p_true − p_ref|
  double control_effort_radps =
      0.0;  ///< RMS of the rotor speed commands' deviation from the vehicle's hover speed
  double command_variation_radps = 0.0;  ///< RMS of the commands' change between records (chattering)
  double estimate_rmse_m = 0.0;          ///< RMS of |p_fed − p_true| (0 on the truth)
  double estimate_velocity_rmse_mps = 0.0;
  double estimate_attitude_rmse_deg = 0.0;
  double wind_rmse_mps = NAN;     ///< of the wind UKF's horizontal estimate (feed-forward only)
  double reallocated_at_s = NAN;  ///< fault-tolerant flight: the re-allocation
  int scored_samples = 0;         ///< 0: every figure above NaN
};

struct ClosedLoopRun {
  FlightLog log;
  std::vector<sim::ControlSample> record;      ///< the loop at the truth rate
  std::vector<WindEstimateSample> wind_track;  ///< with wind_feed_forward
  std::vector<fdi::RotorFaultAlarm> rotor_alarms;
  ClosedLoopMetrics metrics;
};

/// Throws std::invalid_argument for an unflyable configuration (sim::simulate's) and
/// sim::FlightDiverged when the flight diverges (non-finite state or command).
ClosedLoopRun fly_closed_loop(const sim::SimulationConfig& config, const ClosedLoopOptions& options,
                              const std::function<void(double)>& progress = {});

/// The tracking error over a window of the run (fault-tolerant flight: before, during and
/// after the fault): RMS and peak of |p_true − p_ref| over records in [from_s, to_s).
struct WindowError {
  double rmse_m = NAN, peak_m = NAN;
};
WindowError tracking_error(const ClosedLoopRun& run, double from_s, double to_s);

}  // namespace uavkf::control
