#pragma once
// Aiding-sensor models in physical units, each with its own rate and latency: the sample
// carries the time it is valid for (t_s) and the time it reaches the estimator
// (t_received_s = t_s + latency_s).
//
//   GNSS:  p = p_true + n_p (+ a multipath error),  v = v_true + n_v, with the receiver's
//          accuracy fields (1σ) reported as configured — a multipath error is not in them.
//   Baro:  h = −p_z + b + n,  b a random walk (weather/temperature drift), m above origin.
//   Mag:   m_b = S_soft R_bn (m_n + Σ B_dipole(p)) + b_hard + n,  m_n from inclination and
//          declination; local disturbances are magnetic dipoles fixed in the world.
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"

namespace uavkf::sim {

struct GnssParams {
  double rate_hz = 5.0;
  double latency_s = 0.1;
  double horizontal_sigma_m = 0.5;
  double vertical_sigma_m = 1.0;
  double velocity_sigma_mps = 0.1;
  double multipath_probability = 0.0;  ///< per fix
  double multipath_sigma_m = 5.0;      ///< σ of the multipath position error, each axis
};

struct BaroParams {
  double rate_hz = 50.0;
  double latency_s = 0.0;
  double noise_sigma_m = 0.3;
  double bias_random_walk_mps = 0.01;  ///< m/√s
};

/// A local magnetic disturbance (steel, a magnet, power lines): a dipole fixed in NED.
struct MagneticDipole {
  Vec<3> p_n = Vec<3>::Zero();           ///< m
  Vec<3> moment_n_am2 = Vec<3>::Zero();  ///< A·m²
};

struct MagParams {
  double rate_hz = 100.0;
  double latency_s = 0.0;
  double field_strength_gauss = 0.5;
  double inclination_rad = 1.15;  ///< dip, positive down (≈ 66° in central Europe)
  double declination_rad = 0.05;  ///< east of north
  Vec<3> hard_iron_gauss = Vec<3>::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double noise_sigma_gauss = 0.005;
  std::vector<MagneticDipole> disturbances;
};

/// The Earth field in NED from strength, inclination and declination.
Vec<3> earth_field_n(const MagParams& p);

/// A dipole's field at p_n, gauss: B = μ₀/(4π) (3 (m·r̂) r̂ − m) / r³ (Jackson,
/// Classical Electrodynamics, 3rd ed., eq. 5.56), μ₀/(4π) = 1e-7 T·m/A, 1 T = 1e4 G.
Vec<3> dipole_field_n(const MagneticDipole& d, const Vec<3>& p_n);

// Each sensor draws its noise from its own seeded generator.
class GnssReceiver {
 public:
  GnssReceiver(GnssParams p, std::uint64_t seed) : p_(p), rng_(seed) {}
  const GnssParams& params() const { return p_; }
  GnssSample measure(double t_s, const Vec<3>& p_n, const Vec<3>& v_n);

 private:
  GnssParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

class Barometer {
 public:
  Barometer(BaroParams p, std::uint64_t seed) : p_(p), rng_(seed) {}
  const BaroParams& params() const { return p_; }
  BaroSample measure(double t_s, const Vec<3>& p_n);
  double bias() const { return bias_; }

 private:
  BaroParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  double bias_ = 0.0;
};

class Magnetometer {
 public:
  Magnetometer(MagParams p, std::uint64_t seed) : p_(p), field_n_(earth_field_n(p)), rng_(seed) {}
  const MagParams& params() const { return p_; }
  MagSample measure(double t_s, const Vec<3>& p_n, const Eigen::Quaterniond& q_nb);

 private:
  MagParams p_;
  Vec<3> field_n_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

}  // namespace uavkf::sim
