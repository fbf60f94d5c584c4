#include "uavkf/control/sliding_mode.hpp"

#include "uavkf/core/so3.hpp"

namespace uavkf::control {

SlidingModeController::SlidingModeController(const sim::QuadrotorParams& model, SlidingModeGains gains,
                                             sim::ControllerGains position_gains)
    : params_(model),
      gains_(gains),
      position_(model, position_gains),
      mixer_(sim::QuadrotorDynamics(model)) {}

Vec3 SlidingModeController::torque(const Eigen::Quaterniond& q_nb, const Vec3& omega,
                                   const Eigen::Quaterniond& q_des) const {
  const SlidingModeGains& g = gains_;
  const Vec3 e = so3::log(Eigen::Quaterniond(q_des.conjugate() * q_nb));
  const Vec3 s = omega + g.surface_slope.cwiseProduct(e);
  const Vec3 sat = s.cwiseQuotient(g.boundary_layer).cwiseMax(-1.0).cwiseMin(1.0);
  const Vec3 J = params_.inertia_kgm2;
  return sim::gyroscopic_torque(omega, J) -
         J.cwiseProduct(g.surface_slope.cwiseProduct(omega) + g.reaching_gain.cwiseProduct(sat));
}

Vec4 SlidingModeController::command(const sim::ControlInput& in) {
  const sim::AttitudeTarget target = position_.target(in.state, in.reference, in.dt_s);
  return mixer_.speeds(target.thrust_n, torque(in.state.q_nb, in.state.omega_b, target.q_nb));
}

}  // namespace uavkf::control
