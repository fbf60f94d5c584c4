#pragma once
// The attitude estimators the tool compares — the Kalman AHRS (MEKF, UKF) and the
// complementary filters (Madgwick, Mahony) — run over a flight log's IMU and magnetometer:
// shared by `uavkf attitude-bench` (BROAD trials) and the comparison campaigns (simulated
// flights). The magnetometer may be slower than the IMU: the Kalman AHRS fuses each reading
// once, when it arrives; the complementary filters, whose 9D step takes a reading every
// sample, hold the latest one (and run 6D before the first).
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/eval/estimator_family.hpp"

namespace uavkf::app {

/// One attitude per IMU sample; with a covariance of the attitude error (δθ, q = q̂ ⊞ δθ) for
/// the Kalman filters, none (empty) for the complementary ones.
struct AttitudeTrack {
  std::vector<Eigen::Quaterniond> q_nb;
  std::vector<Mat<3, 3>> cov;
};

struct AttitudeEstimator {
  std::string name;
  eval::EstimatorFamily family;  ///< Ekf, Ukf or Complementary
  std::string description;
  std::function<AttitudeTrack(const FlightLog&, bool nine_d)> run;
};

/// In table order: mekf, ukf, madgwick, madgwick-c, mahony.
const std::vector<AttitudeEstimator>& attitude_estimators();

}  // namespace uavkf::app
