#pragma once
// The "attitude" and "ins" applications: estimators over a simulated quadrotor flight (a
// scenario file, flown again for every seed), scored against the simulator's truth at its
// truth rate.
//   attitude: the Kalman AHRS (MEKF, UKF) and the complementary filters (Madgwick, Mahony)
//             on the IMU and magnetometer; RMSE of the attitude error angle, NEES of δθ.
//   ins:      the INS replay (nav/ins_replay.hpp) with and without its innovation gates and
//             accuracy adaptation, with PX4's 24 states and RTS-smoothed; the heading
//             alignment bank without a magnetometer; RMSE of position, NEES of position,
//             velocity and attitude, NIS of the GNSS position rows (the replay's).
//   altitude: the altitude KF on the range finder (and barometer) and the accelerometer,
//             the attitude from the MEKF; RMSE of the height above ground, NEES of height
//             and climb rate, NIS of the range rows.
#include <chrono>
#include <optional>
#include <vector>

#include "campaign.hpp"
#include "scenario/scenario.hpp"
#include "uavkf/nav/ins_replay.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::app {

/// Walks time-stamped samples (IMU samples, INS track points, the truth) along increasing
/// times: the index of the last one at or before each time asked for.
template <class Sample>
class TimeCursor {
 public:
  explicit TimeCursor(const std::vector<Sample>& samples) : samples_(samples) {}
  std::optional<std::size_t> at(double t_s) {
    while (next_ < samples_.size() && samples_[next_].t_s <= t_s + 1e-9) ++next_;
    if (next_ == 0) return std::nullopt;
    return next_ - 1;
  }

 private:
  const std::vector<Sample>& samples_;
  std::size_t next_ = 0;
};

/// The scenario of a spec's flight with `seed` (and the spec's duration) in its config.
scenario::Scenario flight_scenario(const ScenarioSpec& spec, std::uint64_t seed);

/// The scenario's flight simulated with `seed` (and its duration), the config flown in `used`;
/// closed by its [control] table's law and feedback when it has one.
/// Throws std::invalid_argument for a flight too short to estimate anything.
FlightLog fly(const ScenarioSpec& spec, std::uint64_t seed, sim::SimulationConfig* used = nullptr);

/// The INS replay's options for a simulated flight: what the vehicle's designer knows (the
/// declination, the drag coefficient), with the track's covariance kept for the NEES.
nav::InsReplayOptions ins_options(const sim::SimulationConfig& config);

/// An INS track with its covariances (cov_pva, one per track point; empty: NEES NaN) against
/// the flight's truth, from 1 s after the first GNSS fix (the one that placed the position):
/// RMSE of position (rmse), velocity and attitude, NEES of the nine, NIS of the GNSS position
/// rows, the time per IMU sample; the trace of north, east, down.
RunOutput score_ins_track(const FlightLog& log, const std::vector<nav::InsTrackPoint>& track,
                          const std::vector<Mat<9, 9>>& cov_pva, double first_gnss_fix_s,
                          const nav::InnovationStats* gnss, std::chrono::nanoseconds elapsed,
                          bool with_trace);

std::vector<EstimatorInfo> attitude_flight_estimators();
std::vector<EstimatorInfo> ins_flight_estimators();
std::vector<EstimatorInfo> altitude_flight_estimators();

}  // namespace uavkf::app
