#pragma once
// Wind and gust estimation for control (the survey's [27]: Song & Ji 2018, "UKF based two
// time-scale control for a quadrotor with wind-gust disturbances": a UKF estimates the gust
// disturbance, which the position controller then compensates).
//
// A UKF on x = [v_n, w_n, b_a] (velocity, wind, accelerometer bias; 9 states), at the IMU rate,
// its inputs the attitude fed to the controller and the rotor speeds the ESCs report:
//   process      v' = v + dt (g e_z + R_nb F_b(v, w) / m),  w' = w + n_w,  b' = b + n_b
//   specific force (accelerometer)   z_a = F_b(v, w) / m + b_a
//   velocity (the estimate fed back) z_v = v
// F_b is the vehicle's force model (sim::QuadrotorDynamics::wrench: thrust k_T Σω², body and
// rotor drag on the air-relative velocity R_nbᵀ (v − w)), with the controller's nominal
// parameters: nonlinear in v − w through the attitude and the rotor speeds, hence the UKF.
// The velocity separates the accelerometer's bias (what the force model cannot explain of the
// velocity's change) from the wind (what drag makes of it).
// Fed forward: the estimated aerodynamic acceleration a_d = R_nb (F_b(v, w) − F_b(w, w)) / m is
// taken off the reference acceleration, so the position loop (PID or LQR) commands the thrust
// that cancels the gust before the position error builds up. [27] runs a slow and a fast
// estimator; this one runs at the IMU rate and lets the wind's random walk set its bandwidth.
#include <cstddef>
#include <optional>
#include <vector>

#include "uavkf/fdi/rotor_effectiveness.hpp"
#include "uavkf/filters/ukf.hpp"
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/quadrotor.hpp"

namespace uavkf::control {

using sim::Vec3;
using sim::Vec4;

struct WindUkfParams {
  double accel_sigma_mps2 = 0.3;        ///< per IMU sample: noise and vibration
  double velocity_sigma_mps = 0.1;      ///< of the velocity fed back
  double velocity_process_sigma = 0.3;  ///< m/s/√s: what the force model leaves out
  double wind_walk_mps = 1.5;           ///< m/s/√s: how fast a gust may change the wind
  double accel_bias_walk_mps2 = 0.003;  ///< m/s²/√s
  double initial_wind_sigma_mps = 3.0;
  double initial_accel_bias_sigma_mps2 = 0.5;
};

/// The UKF's process: the inputs (attitude, rotor speeds) are set before each prediction.
struct WindProcess {
  using State = Vec<9>;
  const sim::QuadrotorDynamics* vehicle = nullptr;
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();
  Vec4 rotor_speed_radps = Vec4::Zero();
  double q_v = 0.0, q_w = 0.0, q_b = 0.0;  ///< variances per second
  State operator()(const State& x, double dt) const;
  Mat<9, 9> Q(double dt) const;
};

class WindDisturbanceUkf {
 public:
  explicit WindDisturbanceUkf(const sim::QuadrotorParams& model, WindUkfParams p = {});
  // Its process model points at its own vehicle: not copied or moved.
  WindDisturbanceUkf(const WindDisturbanceUkf&) = delete;
  WindDisturbanceUkf& operator=(const WindDisturbanceUkf&) = delete;

  /// One IMU sample: predicted over its dt with the attitude and rotor speeds, corrected by its
  /// specific force and, when given, by the velocity fed back. Non-finite input is skipped
  /// (InvalidInput, estimate unchanged).
  Status step(const ImuSample& imu, const Eigen::Quaterniond& q_nb, const Vec4& rotor_speed_radps,
              const std::optional<Vec3>& velocity_n);

  Vec3 wind_n() const { return belief_.mean.segment<3>(3); }
  Mat<3, 3> wind_covariance() const { return belief_.cov.block<3, 3>(3, 3); }
  /// The aerodynamic acceleration at the estimate (NED, m/s²), for the attitude q_nb.
  Vec3 disturbance_accel_n(const Eigen::Quaterniond& q_nb) const;

 private:
  WindUkfParams p_;
  sim::QuadrotorDynamics vehicle_;
  Ukf<WindProcess> ukf_;
  Gaussian<Vec<9>> belief_;
};

struct WindEstimateSample {
  double t_s;
  Vec3 wind_n;
};

/// A controller whose reference acceleration has the UKF's disturbance taken off: the inner
/// law (PID, LQR, sliding mode) is unchanged. The UKF runs on the log's IMU samples and ESC
/// speeds as they come.
class WindFeedForward final : public sim::Controller {
 public:
  WindFeedForward(sim::Controller& inner, const sim::QuadrotorParams& model, WindUkfParams p = {});

  Vec4 command(const sim::ControlInput& in) override;
  bool set_rotor_effectiveness(const Vec4& e) override { return inner_.set_rotor_effectiveness(e); }

  /// The wind estimate at every IMU sample (the estimator's own track, scored against the truth).
  const std::vector<WindEstimateSample>& track() const { return track_; }

 private:
  sim::Controller& inner_;
  WindDisturbanceUkf ukf_;
  std::size_t speed_index_ = 0;  // where the ESC speeds' track reached (fdi::RotorSpeedTrack)
  std::size_t imu_ = 0;
  std::vector<WindEstimateSample> track_;
};

}  // namespace uavkf::control
