#include "uavkf/control/wind_feed_forward.hpp"

#include <cmath>

namespace uavkf::control {
namespace {

// The body force of the model at velocity v and wind w (healthy rotors).
Vec3 force_b(const sim::QuadrotorDynamics& vehicle, const Eigen::Quaterniond& q_nb, const Vec4& speed,
             const Vec3& v_n, const Vec3& wind_n) {
  sim::QuadrotorState s;
  s.q_nb = q_nb;
  s.v_n = v_n;
  s.rotor_speed_radps = speed;
  return vehicle.wrench(s, wind_n).force_b;
}

struct SpecificForce {
  static constexpr int kDim = 3;
  const WindProcess& in;
  Vec3 operator()(const Vec<9>& x) const {
    return force_b(*in.vehicle, in.q_nb, in.rotor_speed_radps, x.head<3>(), x.segment<3>(3)) /
               in.vehicle->params().mass_kg +
           x.tail<3>();
  }
};

struct Velocity {
  static constexpr int kDim = 3;
  Mat<3, 9> H() const { return (Mat<3, 9>() << Mat<3, 3>::Identity(), Mat<3, 6>::Zero()).finished(); }
  Vec3 operator()(const Vec<9>& x) const { return x.head<3>(); }
};

}  // namespace

WindProcess::State WindProcess::operator()(const State& x, double dt) const {
  const sim::QuadrotorParams& p = vehicle->params();
  State out = x;
  const Vec3 f = force_b(*vehicle, q_nb, rotor_speed_radps, x.head<3>(), x.segment<3>(3));
  out.head<3>() += dt * (Vec3{0.0, 0.0, p.gravity_mps2} + q_nb * f / p.mass_kg);
  return out;
}

Mat<9, 9> WindProcess::Q(double dt) const {
  Vec<9> d;
  d << Vec3::Constant(q_v * dt), Vec3::Constant(q_w * dt), Vec3::Constant(q_b * dt);
  return d.asDiagonal();
}

WindDisturbanceUkf::WindDisturbanceUkf(const sim::QuadrotorParams& model, WindUkfParams p)
    : p_(p), vehicle_(model), ukf_(WindProcess{}) {
  ukf_.model.vehicle = &vehicle_;
  ukf_.model.q_v = p.velocity_process_sigma * p.velocity_process_sigma;
  ukf_.model.q_w = p.wind_walk_mps * p.wind_walk_mps;
  ukf_.model.q_b = p.accel_bias_walk_mps2 * p.accel_bias_walk_mps2;
  Vec<9> var;
  var << Vec3::Constant(1.0), Vec3::Constant(p.initial_wind_sigma_mps * p.initial_wind_sigma_mps),
      Vec3::Constant(p.initial_accel_bias_sigma_mps2 * p.initial_accel_bias_sigma_mps2);
  belief_ = {Vec<9>::Zero(), var.asDiagonal()};
}

Status WindDisturbanceUkf::step(const ImuSample& imu, const Eigen::Quaterniond& q_nb, const Vec4& speed,
                                const std::optional<Vec3>& velocity_n) {
  if (!imu.accel_mps2.allFinite() || !(imu.dt_s > 0.0) || !q_nb.coeffs().allFinite() || !speed.allFinite() ||
      (velocity_n && !velocity_n->allFinite()))
    return Status::InvalidInput;
  ukf_.model.q_nb = q_nb;
  ukf_.model.rotor_speed_radps = speed;
  Gaussian<Vec<9>> b = belief_;
  if (const Status s = ukf_.predict(b, imu.dt_s); s != Status::Accepted) return s;
  const double ra = p_.accel_sigma_mps2 * p_.accel_sigma_mps2;
  if (const auto r = ukf_.update(b, SpecificForce{ukf_.model}, imu.accel_mps2, Mat<3, 3>::Identity() * ra);
      r.status == Status::NumericalFailure)
    return r.status;
  if (velocity_n) {
    const double rv = p_.velocity_sigma_mps * p_.velocity_sigma_mps;
    if (const auto r = ukf_.update(b, Velocity{}, *velocity_n, Mat<3, 3>::Identity() * rv);
        r.status == Status::NumericalFailure)
      return r.status;
  }
  belief_ = b;
  return Status::Accepted;
}

Vec3 WindDisturbanceUkf::disturbance_accel_n(const Eigen::Quaterniond& q_nb) const {
  const Vec3 v = belief_.mean.head<3>(), w = belief_.mean.segment<3>(3);
  const Vec4 speed = ukf_.model.rotor_speed_radps;
  return q_nb * (force_b(vehicle_, q_nb, speed, v, w) - force_b(vehicle_, q_nb, speed, w, w)) /
         vehicle_.params().mass_kg;
}

WindFeedForward::WindFeedForward(sim::Controller& inner, const sim::QuadrotorParams& model, WindUkfParams p)
    : inner_(inner), ukf_(model, p) {}

Vec4 WindFeedForward::command(const sim::ControlInput& in) {
  const FlightLog& log = in.log;
  if (log.motors.empty()) return inner_.command(in);
  fdi::RotorSpeedTrack speeds(log.motors, speed_index_);
  // Each new IMU sample once the ESC speeds cover its middle; the velocity fed back corrects
  // the newest.
  std::size_t last = imu_;
  while (last < log.imu.size() && log.motors.back().t_s >= log.imu[last].t_s - 0.5 * log.imu[last].dt_s)
    ++last;
  for (; imu_ < last; ++imu_) {
    const ImuSample& s = log.imu[imu_];
    const std::optional<Vec3> v = imu_ + 1 == last ? std::optional<Vec3>(in.state.v_n) : std::nullopt;
    if (ukf_.step(s, in.state.q_nb, speeds.at(s.t_s - 0.5 * s.dt_s), v) == Status::Accepted)
      track_.push_back({s.t_s, ukf_.wind_n()});
  }
  speed_index_ = speeds.index();
  sim::Reference ref = in.reference;
  if (!track_.empty()) ref.a_n -= ukf_.disturbance_accel_n(in.state.q_nb);
  return inner_.command({in.t_s, in.dt_s, in.state, ref, log});
}

}  // namespace uavkf::control
