#pragma once
// The BROAD orientation error (Laidig et al., "BROAD — A Benchmark for Robust Inertial
// Orientation Estimation", Data 6(7):72, 2021; the dataset's broad_utils.py). With both
// orientations body → world and the world z axis vertical,
//
//   q_err = q_est ⊗ q_ref⁻¹ = [w, x, y, z]           (the error expressed in the world frame)
//   total        2 acos |w|
//   heading      2 atan(|z| / |w|)                   (the part about the vertical)
//   inclination  2 acos √(w² + z²)                   (the rest: the tilt error)
//
// All three are the same in ENU and NED (the vertical only changes sign) and do not depend on
// the body frame.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "uavkf/data/flight_log.hpp"

namespace uavkf::eval {

struct AttitudeError {
  double total_rad;
  double heading_rad;
  double inclination_rad;
};

/// The three errors of one sample; both quaternions are normalised first.
AttitudeError attitude_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_ref);

struct AttitudeRmse {
  double total_rmse_deg;
  double heading_rmse_deg;
  double inclination_rmse_deg;
  std::size_t samples;  ///< movement samples with a reference (NaN rows are skipped)
};

/// The BROAD per-trial RMSE of estimates q_nb (NED, one per truth sample; a trial's
/// `log.truth` and `movement`, io/broad.hpp), computed as documented: both rotated into ENU,
/// q_err = q_est ⊗ q_opt⁻¹, RMSE over the movement samples whose reference is a rotation (not
/// NaN: the authors' nanmean; nor of a norm other than 1). NaN RMSEs when no sample counts;
/// std::invalid_argument when the sizes differ.
AttitudeRmse broad_attitude_rmse(const std::vector<Eigen::Quaterniond>& q_nb_est,
                                 const std::vector<TruthSample>& truth,
                                 const std::vector<std::uint8_t>& movement);

}  // namespace uavkf::eval
