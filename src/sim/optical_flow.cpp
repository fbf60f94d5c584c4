#include "uavkf/sim/optical_flow.hpp"

#include <cmath>

#include "uavkf/sim/range_finder.hpp"

namespace uavkf::sim {

void OpticalFlowSensor::integrate(double dt_s, const Vec<3>& p_n, const Vec<3>& v_n,
                                  const Eigen::Quaterniond& q_nb, const Vec<3>& omega_b) {
  gyro_ += omega_b * dt_s;
  flow_ += omega_b.head<2>() * dt_s;
  dt_ += dt_s;
  const std::optional<double> d = distance_to_ground(p_.ground_z_n_m, p_n, q_nb);
  if (!d || *d < p_.min_distance_m || *d > p_.max_distance_m) return;
  const Vec<3> v_b = q_nb.conjugate() * v_n;
  flow_ += Vec<2>{v_b.y(), -v_b.x()} / *d * dt_s;
  textured_dt_ += dt_s;
}

FlowSample OpticalFlowSensor::measure(double t_s) {
  const Vec<2> noise{normal_(rng_), normal_(rng_)};
  FlowSample s{t_s,   t_s + p_.latency_s,
               dt_,   flow_ + p_.flow_noise_radps * dt_ * noise,
               gyro_, dt_ > 0.0 ? textured_dt_ / dt_ : 0.0};
  flow_.setZero();
  gyro_.setZero();
  dt_ = textured_dt_ = 0.0;
  return s;
}

}  // namespace uavkf::sim
