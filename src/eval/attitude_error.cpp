#include "uavkf/eval/attitude_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace uavkf::eval {
namespace {

// How far from 1 a reference quaternion's norm may be (OptiTrack's are unit to 1e-7).
constexpr double kReferenceNormTolerance = 1e-3;

}  // namespace

AttitudeError attitude_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_ref) {
  const Eigen::Quaterniond e = (q_est.normalized() * q_ref.normalized().conjugate()).normalized();
  const double w = std::abs(e.w()), z = std::abs(e.z());
  // Clamped as the authors' np.clip: rounding may leave |w| a little above 1.
  return {2.0 * std::acos(std::min(w, 1.0)), 2.0 * std::atan2(z, w),
          2.0 * std::acos(std::min(std::hypot(w, z), 1.0))};
}

AttitudeRmse broad_attitude_rmse(const std::vector<Eigen::Quaterniond>& q_nb_est,
                                 const std::vector<TruthSample>& truth,
                                 const std::vector<std::uint8_t>& movement) {
  if (q_nb_est.size() != truth.size() || movement.size() != truth.size())
    throw std::invalid_argument("broad_attitude_rmse: " + std::to_string(q_nb_est.size()) +
                                " estimates for " + std::to_string(truth.size()) + " samples");
  // NED -> ENU, the inverse of the reader's rotation (a half turn: its own inverse).
  const Eigen::Quaterniond q_enu_ned(0.0, std::numbers::sqrt2 / 2, std::numbers::sqrt2 / 2, 0.0);
  double total = 0.0, heading = 0.0, inclination = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    // A reference that is not a rotation (lost markers: NaN; a zero or corrupt quaternion) is
    // no reference: skipped like the authors' NaN rows, not scored as a 180 deg error.
    const Eigen::Vector4d& q_ref = truth[k].q_nb.coeffs();
    if (!movement[k] || !q_ref.allFinite() || std::abs(q_ref.norm() - 1.0) > kReferenceNormTolerance)
      continue;
    const AttitudeError e = attitude_error(q_enu_ned * q_nb_est[k], q_enu_ned * truth[k].q_nb);
    total += e.total_rad * e.total_rad;
    heading += e.heading_rad * e.heading_rad;
    inclination += e.inclination_rad * e.inclination_rad;
    ++n;
  }
  const auto rmse_deg = [n](double sum) {
    return n == 0 ? std::numeric_limits<double>::quiet_NaN()
                  : std::sqrt(sum / static_cast<double>(n)) * 180.0 / std::numbers::pi;
  };
  return {rmse_deg(total), rmse_deg(heading), rmse_deg(inclination), n};
}

}  // namespace uavkf::eval
