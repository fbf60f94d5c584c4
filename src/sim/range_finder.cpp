#include "uavkf/sim/range_finder.hpp"

#include <cmath>

namespace uavkf::sim {

std::optional<double> distance_to_ground(double ground_z_n_m, const Vec<3>& p_n,
                                         const Eigen::Quaterniond& q_nb) {
  const double cos_tilt = (q_nb * Vec<3>::UnitZ()).z();
  if (cos_tilt <= 1e-6) return std::nullopt;
  return (ground_z_n_m - p_n.z()) / cos_tilt;
}

std::optional<RangeSample> RangeFinder::measure(double t_s, const Vec<3>& p_n,
                                                const Eigen::Quaterniond& q_nb) {
  // Draw every random number on every call, so whether a sample is delivered never shifts
  // the stream of later draws (a run differs from another only where it has to).
  const double noise = p_.noise_sigma_m * normal_(rng_);
  const bool dropped = uniform_(rng_) < p_.dropout_probability;
  const std::optional<double> d = distance_to_ground(p_.ground_z_n_m, p_n, q_nb);
  const bool too_tilted = (q_nb * Vec<3>::UnitZ()).z() < std::cos(p_.max_tilt_rad);
  if (dropped || !d || too_tilted || *d < p_.min_range_m || *d > p_.max_range_m) return std::nullopt;
  return RangeSample{t_s, t_s + p_.latency_s, *d + noise};
}

}  // namespace uavkf::sim
