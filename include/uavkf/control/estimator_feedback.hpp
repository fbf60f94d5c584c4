#pragma once
// The estimator in the loop: the INS run on the sensor samples as the simulator produces them,
// each aiding sample handed over when it reaches the estimator (t_received_s), through PX4
// EKF2's delayed fusion horizon and output predictor (nav/fusion_horizon.hpp) — so the
// controller is fed what a flight controller has: the current-time output, with the IMU's
// rate and every aiding sensor's latency, not the truth.
//
// Start-up: the INS is levelled on the first IMU sample and headed on the first magnetometer
// reading (TRIAD), at the take-off point known to the operator (the initial state's position,
// σ initial_position_sigma_m); until both samples exist (the first few ms) the controller is
// fed the pre-flight state. The body rate fed is the newest gyro sample less the estimated bias.
#include <cstddef>
#include <memory>

#include "uavkf/nav/fusion_horizon.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/nav/kalman_ahrs.hpp"
#include "uavkf/sim/closed_loop.hpp"
#include "uavkf/sim/sensors.hpp"

namespace uavkf::control {

struct InsFeedbackParams {
  nav::InsParams ins = [] {
    nav::InsParams p;
    p.declination_rad = sim::MagParams{}.declination_rad;  // the simulated place's
    return p;
  }();
  nav::InsAids aids;
  /// Tighter than PX4's defaults for a controller: a horizon just above the GNSS's latency
  /// (0.12 s for the simulated 0.1 s) and output time constants of 0.1 s (EKF2_TAU_VEL/POS
  /// 0.25) — the output dead-reckons less between corrections. Chosen on one test flight
  /// (tests/control/test_closed_loop.cpp, seed 1: LQR tracking 0.130 → 0.095 m with RTK-grade
  /// GNSS); the campaign scores other seeds.
  nav::FusionHorizonParams horizon{.horizon_s = 0.12, .output = {.tau_vel_s = 0.1, .tau_pos_s = 0.1}};
  double initial_position_sigma_m = 1.0;
};

template <class Ins>
class InsFeedback final : public sim::StateFeedback {
 public:
  using Horizon = nav::FusionHorizon<Ins>;

  explicit InsFeedback(const sim::QuadrotorState& preflight, InsFeedbackParams p = {});
  ~InsFeedback() override;

  sim::QuadrotorState state(double t_s, const sim::QuadrotorState& truth, const FlightLog& log) override;

  /// Null until the INS is initialised.
  const Horizon* horizon() const { return horizon_.get(); }

 private:
  InsFeedbackParams p_;
  sim::QuadrotorState fed_;
  std::unique_ptr<Horizon> horizon_;  // ~40 kB of ring buffers: allocated once, at start-up
  std::size_t imu_ = 0, gnss_ = 0, baro_ = 0, mag_ = 0;
};

/// The attitude estimator alone in the loop: attitude and body rate from the Kalman AHRS (the
/// MEKF on the IMU and the magnetometer, nav/kalman_ahrs.hpp), position and velocity the
/// truth's — what the attitude estimate alone costs the controller (the INS feedback adds
/// the position's cost). The AHRS's defaults are BROAD's (hand-held motion).
class AhrsFeedback final : public sim::StateFeedback {
 public:
  /// `p`: the AHRS's parameters, its declination the place's (fly_closed_loop sets the flight's).
  explicit AhrsFeedback(const sim::QuadrotorState& preflight, nav::KalmanAhrsParams p = {});

  sim::QuadrotorState state(double t_s, const sim::QuadrotorState& truth, const FlightLog& log) override;

  const nav::KalmanAhrs<Ekf<nav::GyroAttitudeModel>>& ahrs() const { return ahrs_; }

 private:
  nav::KalmanAhrs<Ekf<nav::GyroAttitudeModel>> ahrs_;
  sim::QuadrotorState fed_;
  std::size_t imu_ = 0, mag_ = 0;
};

using InsEkfFeedback = InsFeedback<nav::InsEkf>;
using InsUkfFeedback = InsFeedback<nav::InsUkf>;
extern template class InsFeedback<nav::InsEkf>;
extern template class InsFeedback<nav::InsUkf>;

}  // namespace uavkf::control
