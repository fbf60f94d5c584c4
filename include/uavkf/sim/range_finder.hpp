#pragma once
// A downward range finder (sonar, ToF or lidar) over flat ground at z_n = ground_z_n_m:
//   r = (z_ground − p_z) / cos θ + n,   cos θ = (R_nb e_z)·e_z (the tilt of z_b from vertical),
// delivered only inside [min_range_m, max_range_m] and below max_tilt_rad, and lost with
// dropout_probability (specular surfaces, missed echoes) — the range limits and dropouts the
// survey's sonar/accelerometer altitude filter (its ref. [24]) has to live with.
#include <cstdint>
#include <optional>
#include <random>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"

namespace uavkf::sim {

/// Defaults: an ultrasonic sensor of the MaxBotix MB1240 class (0.2–7 m, ~2–3 cm noise).
struct RangeFinderParams {
  bool enabled = true;
  double rate_hz = 20.0;
  double latency_s = 0.0;
  double min_range_m = 0.2;
  double max_range_m = 7.0;
  double max_tilt_rad = 0.5;  ///< beyond it the echo misses (≈ 29°)
  double noise_sigma_m = 0.03;
  double dropout_probability = 0.02;
  double ground_z_n_m = 0.0;  ///< the ground plane, NED z (0: the origin is on the ground)
};

/// Distance from p_n along z_b to the ground plane; nullopt when z_b does not point down.
std::optional<double> distance_to_ground(double ground_z_n_m, const Vec<3>& p_n,
                                         const Eigen::Quaterniond& q_nb);

class RangeFinder {
 public:
  RangeFinder(RangeFinderParams p, std::uint64_t seed) : p_(p), rng_(seed) {}
  const RangeFinderParams& params() const { return p_; }
  /// nullopt: out of range, too tilted, or dropped.
  std::optional<RangeSample> measure(double t_s, const Vec<3>& p_n, const Eigen::Quaterniond& q_nb);

 private:
  RangeFinderParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace uavkf::sim
