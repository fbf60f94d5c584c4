#pragma once
// The "fdi" application: the residual tests of fdi/ on the INS's innovations (the
// Gated-Adaptive-EKF replay of a simulated flight whose scenario injects sensor faults), one
// estimator row per test (named as fdi::to_string: chi2, window-chi2, glr, cusum, sprt), each
// test alone with its thresholds set from 1 false alarm per flight hour, shared by the INS's
// channels (each channel 1/K per hour for K channels). Scored against the scenario's faults (dropouts are
// data loss, not faults a residual shows; IMU faults have no residual of their own and are not scored):
//   detection     the first alarm episode (alarms less than 1 s apart) on one of the faulty
//                 sensor's channels that starts inside the fault's window; its delay from the
//                 fault's start. RMSE: the delay's RMS over the runs that detected;
//   isolation     the first episode on any channel inside the window is the faulty sensor's;
//   false alarms  episodes on any channel that start in the fault-free flight before the first
//                 fault (of any kind, scored or not), from
//                 10 s after the first GNSS fix (the INS's alignment), per hour of that time
//                 (after a fault the filter takes tens of seconds to forget it);
//   ROC           the same at 0.1, 1, 10, 100 and 1000 false alarms per flight hour (the
//                 thresholds' design rate): the detection probability against the measured
//                 false-alarm rate; NaN at a rate no test can be set for on a slow channel.
// extra (means over the runs): detection_delay_s, false_alarms_per_hour, missed_detection_rate,
// isolation_accuracy, roc_design_<rate>, roc_detection_<rate>, roc_false_alarms_<rate>; and the
// INS's position RMSE (position_rmse_m, RMS), the filter the tests watch being fault-unaware,
// and the same over the first scored fault and after it (position_rmse_fault_m,
// position_rmse_after_m, RMS). The fault-tolerant INS rows (cusum-exclusion, robust-adaptive):
// fault_tolerant_ins_cases.hpp; the rotor-fault rows (two-stage-kf, adaptive-augmented-kf):
// rotor_fault_cases.hpp.
#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "campaign.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::app {

/// From the first GNSS fix, the INS's alignment (s): false alarms count only after it.
inline constexpr double kFdiAlignmentS = 10.0;
/// The false alarms per flight hour every row's thresholds are set from (shared by the channels).
inline constexpr double kFdiDesignRate = 1.0;

std::vector<EstimatorInfo> fdi_estimators();

/// Whether an fdi row runs on a flight: each family of rows scores one kind of fault (the
/// residual tests and the fault-tolerant INS a sensor fault on an aiding sensor, the rotor rows
/// a rotor's loss of effectiveness), so a scenario runs by default the rows of the faults it
/// injects.
bool fdi_estimator_applies(const sim::SimulationConfig& flight, const std::string& estimator);

/// Whether the fdi rows score a sensor fault (not a dropout, on an aiding sensor).
bool scored_sensor_fault(const sim::SensorFault& f);

/// A fault a row is scored on: its window, the flight's end at most.
struct FaultWindow {
  double start_s, end_s;
};

/// A scored sensor fault and the INS channels it shows in ("gnss position", "gnss velocity";
/// "baro"; ...): the flight's, starting before `end_s`, in its order.
struct SensorFaultWindow {
  FaultWindow window;
  std::vector<std::string> channels;
};
std::vector<SensorFaultWindow> sensor_fault_windows(const sim::SimulationConfig& flight, double end_s);

/// Every fdi row's scoring, on its alarms (their start times) against the faults:
///   detection     the first alarm inside a fault's window that names the faulty sensor
///                 (`names(alarm, fault)`: its channel, rotor or unit); delay_s its mean
///                 delay from the fault's start over the faults detected;
///   isolation     the first alarm inside the window names it (over the windows with one);
///   false alarms  alarms in [from_s, first_fault_s), per hour of that time.
struct FdiScore {
  double delay_s = NAN, detected = NAN, isolated = NAN, false_alarms_per_hour = NAN;
};
FdiScore score_alarms(const std::vector<double>& alarm_s, const std::vector<FaultWindow>& faults,
                      const std::function<bool(std::size_t alarm, std::size_t fault)>& names, double from_s,
                      double first_fault_s);

/// score_alarms for alarms on named channels against sensor faults.
FdiScore score_channel_alarms(const std::vector<double>& alarm_s,
                              const std::vector<std::string>& alarm_channel,
                              const std::vector<SensorFaultWindow>& faults, double from_s,
                              double first_fault_s);

/// The four figures every fdi row carries (detection_delay_s, also the RMSE;
/// missed_detection_rate, isolation_accuracy, false_alarms_per_hour) into `m`.
void record_score(const FdiScore& s, RunMetrics& m);

/// The start of the flight's first fault of any kind (scored or not, a dropout, a rotor
/// fault), the flight's end without one: false alarms count before it.
double first_fault_s(const sim::SimulationConfig& flight, double end_s);

/// The extra figures that are averaged over the runs (the others are RMS'd).
const std::set<std::string>& fdi_mean_extras();

}  // namespace uavkf::app
