#include "uavkf/sim/sensors.hpp"

#include <cmath>

namespace uavkf::sim {

Vec<3> earth_field_n(const MagParams& p) {
  const double h = p.field_strength_gauss * std::cos(p.inclination_rad);  // horizontal part
  return {h * std::cos(p.declination_rad), h * std::sin(p.declination_rad),
          p.field_strength_gauss * std::sin(p.inclination_rad)};
}

GnssSample GnssReceiver::measure(double t_s, const Vec<3>& p_n, const Vec<3>& v_n) {
  GnssSample s{
      t_s, t_s + p_.latency_s, p_n, v_n, p_.horizontal_sigma_m, p_.vertical_sigma_m, p_.velocity_sigma_mps};
  s.p_n.x() += p_.horizontal_sigma_m * normal_(rng_);
  s.p_n.y() += p_.horizontal_sigma_m * normal_(rng_);
  s.p_n.z() += p_.vertical_sigma_m * normal_(rng_);
  for (int i = 0; i < 3; ++i) s.v_n(i) += p_.velocity_sigma_mps * normal_(rng_);
  // Every draw on every fix, so switching multipath on changes no other fix's noise.
  const bool multipath = uniform_(rng_) < p_.multipath_probability;
  const Vec<3> error{normal_(rng_), normal_(rng_), normal_(rng_)};
  if (multipath) s.p_n += p_.multipath_sigma_m * error;
  return s;
}

BaroSample Barometer::measure(double t_s, const Vec<3>& p_n) {
  bias_ += p_.bias_random_walk_mps * std::sqrt(1.0 / p_.rate_hz) * normal_(rng_);
  return {t_s, t_s + p_.latency_s, -p_n.z() + bias_ + p_.noise_sigma_m * normal_(rng_)};
}

Vec<3> dipole_field_n(const MagneticDipole& d, const Vec<3>& p_n) {
  const Vec<3> r = p_n - d.p_n;
  const double dist = r.norm();
  if (dist < 1e-3) return Vec<3>::Zero();  // inside the source: the model does not apply
  const Vec<3> u = r / dist;
  constexpr double kMu0Over4PiGauss = 1e-7 * 1e4;
  return kMu0Over4PiGauss * (3.0 * d.moment_n_am2.dot(u) * u - d.moment_n_am2) / (dist * dist * dist);
}

MagSample Magnetometer::measure(double t_s, const Vec<3>& p_n, const Eigen::Quaterniond& q_nb) {
  Vec<3> field = field_n_;
  for (const MagneticDipole& d : p_.disturbances) field += dipole_field_n(d, p_n);
  Vec<3> m = p_.soft_iron * (q_nb.conjugate() * field) + p_.hard_iron_gauss;
  for (int i = 0; i < 3; ++i) m(i) += p_.noise_sigma_gauss * normal_(rng_);
  return {t_s, t_s + p_.latency_s, m};
}

}  // namespace uavkf::sim
