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
#include <vector>

#include "campaign.hpp"

namespace uavkf::app {

std::vector<EstimatorInfo> attitude_flight_estimators();
std::vector<EstimatorInfo> ins_flight_estimators();
std::vector<EstimatorInfo> altitude_flight_estimators();

}  // namespace uavkf::app
