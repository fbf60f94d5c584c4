#pragma once
// The output predictor of a delayed-horizon INS: a strapdown INS at the current time, driven
// by every new IMU sample, that tracks the estimator running `horizon` behind it with a
// complementary filter. The scheme is PX4 EKF2's (src/modules/ekf2/EKF/output_predictor/
// output_predictor.cpp: calculateOutputStates, correctOutputStates,
// applyCorrectionToOutputBuffer; earlier in ekf.cpp), after Riseborough's ECL EKF:
//
//   propagate (every IMU sample k, current time):
//     x_k = f(x_{k−1}, dθ_k + c_θ, dv_k)  — the filter's own InsMechanisation (ins/mechanisation.hpp)
//                                          with the filter's latest bias estimates
//     the output state at t_k is appended to the history (one entry per IMU sample: the
//     same time coordinates as the fusion horizon's IMU buffer — PX4's _output_buffer).
//   correct (after each estimator step at the delayed time t_d, state x̂_d):
//     x_o(t_d) = the history entry at t_d (the output state the INS had for that time)
//     attitude: δθ = Log(q̂_d⁻¹ ⊗ q_o(t_d)) (body frame),  c_θ = −δθ · ½ Δt_imu / τ_delay,
//               τ_delay = max(t_now − t_d, Δt_imu): held and added to every following delta
//               angle — a gain that keeps the damping of the loop (whose feedback arrives one
//               horizon late) near 0.7 whatever the delay;
//     velocity: e_v = v̂_d − v_o(t_d),  I_v += e_v,  Δv = e_v k_v + I_v k_v² / 10,  k_v = Δt_f / τ_vel
//     position: e_p = p̂_d − p_o(t_d),  I_p += e_p,  Δp = e_p k_p + I_p k_p² / 10,  k_p = Δt_f / τ_pos
//     Δv and Δp are added to every history entry and to the current output, so the part of
//     the correction loop the history spans has no delay — which allows the tight time
//     constants τ_vel = τ_pos = 0.25 s (EKF2_TAU_VEL, EKF2_TAU_POS defaults).
//   (Δt_imu, Δt_f: running averages of the IMU and estimator-update intervals, as PX4's.)
//
// The output is smooth (no jump when a late GNSS fix corrects the delayed state) and in the
// current time; its error is the delayed estimator's plus ~τ of IMU dead reckoning.
// Not done here: PX4's alternative vertical (down position/velocity) channel and its
// reset handlers (a reset of the estimator is followed by align(), which jumps).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include <Eigen/Geometry>

#include "uavkf/core/ring_buffer.hpp"
#include "uavkf/core/so3.hpp"
#include "uavkf/core/status.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/mechanisation.hpp"

namespace uavkf::nav {

struct OutputPredictorParams {
  double tau_vel_s = 0.25;  ///< s; velocity tracking time constant (PX4 EKF2_TAU_VEL); clamped to [Δt_f, 10]
  double tau_pos_s = 0.25;  ///< s; position tracking time constant (PX4 EKF2_TAU_POS); clamped to [Δt_f, 10]
  double gravity_mps2 = 9.80665;  ///< as the estimator's (InsParams::gravity_mps2)
};

/// The navigation solution at one IMU sample time (NED n, FRD b).
struct NavOutput {
  double t_s = -std::numeric_limits<double>::infinity();  ///< −∞ before the first IMU sample
  Vec<3> p_n = Vec<3>::Zero();                            ///< m
  Vec<3> v_n = Vec<3>::Zero();                            ///< m/s
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();
};

/// The output's distance from the delayed estimate at the latest correction (PX4's
/// _output_tracking_error): how far the output had drifted before being pulled back.
struct OutputTracking {
  double attitude_rad = 0.0;
  double velocity_mps = 0.0;
  double position_m = 0.0;
  bool corrected = false;  ///< false: no history entry at the delayed time, nothing corrected
};

/// kHistory: entries of output history; at least the horizon in IMU samples + 2.
template <std::size_t kHistory>
class OutputPredictor {
 public:
  explicit OutputPredictor(OutputPredictorParams p = {}) : p_(p), mech_{.gravity_mps2 = p.gravity_mps2} {}

  /// Puts the output at the estimator's state x (its biases too) valid at t_s, and forgets
  /// the history, the integrators and the held attitude correction (PX4 alignOutputFilter
  /// at start-up). Call it after the estimator is (re)initialised.
  template <InsStateLayout S>
  void align(double t_s, const S& x) {
    out_ = NavOutput{t_s, x.template get<kPos>(), x.template get<kVel>(), x.template get<kAtt>()};
    b_g_ = x.template get<kGyroBias>();
    b_a_ = x.template get<kAccelBias>();
    history_.clear();
    delta_angle_corr_.setZero();
    vel_integ_.setZero();
    pos_integ_.setZero();
    tracking_ = {};
  }

  /// One IMU sample at the current time: strapdown step, appended to the history.
  Status propagate(const ImuSample& imu) {
    if (!(imu.dt_s > 0.0) || !std::isfinite(imu.t_s) || !imu.delta_angle_rad.allFinite() ||
        !imu.delta_velocity_mps.allFinite())
      return Status::InvalidInput;
    dt_imu_avg_ = dt_imu_avg_ > 0.0 ? 0.8 * dt_imu_avg_ + 0.2 * imu.dt_s : imu.dt_s;
    mech_.delta_angle = imu.delta_angle_rad + delta_angle_corr_;
    mech_.delta_velocity = imu.delta_velocity_mps;
    const InsState x(out_.p_n, out_.v_n, out_.q_nb, b_g_, b_a_, Vec<1>::Zero());
    const InsState y = mech_(x, imu.dt_s);
    out_ = NavOutput{imu.t_s, y.get<kPos>(), y.get<kVel>(), y.get<kAtt>()};
    history_.push(out_);
    return Status::Accepted;
  }

  /// Pulls the output towards the estimator's state x_d valid at t_delayed_s (an IMU sample
  /// time still in the history), dt_s after the estimator's previous step. Returns false,
  /// correcting nothing, when the history has no entry at t_delayed_s.
  template <InsStateLayout S>
  bool correct(double t_delayed_s, double dt_s, const S& x_d) {
    constexpr double kTimeEpsilon = 1e-9;
    while (!history_.empty() && history_.oldest().t_s < t_delayed_s - kTimeEpsilon) history_.pop_oldest();
    tracking_.corrected = false;
    if (history_.empty() || std::abs(history_.oldest().t_s - t_delayed_s) > kTimeEpsilon || !(dt_s > 0.0))
      return false;
    const NavOutput& delayed = history_.oldest();
    b_g_ = x_d.template get<kGyroBias>();
    b_a_ = x_d.template get<kAccelBias>();

    const Vec<3> dtheta =
        so3::log<double>(Eigen::Quaterniond(x_d.template get<kAtt>().conjugate() * delayed.q_nb));
    const double time_delay = std::max(out_.t_s - t_delayed_s, dt_imu_avg_);
    delta_angle_corr_ = -dtheta * (0.5 * dt_imu_avg_ / time_delay);

    dt_filter_avg_ = dt_filter_avg_ > 0.0 ? 0.8 * dt_filter_avg_ + 0.2 * dt_s : dt_s;
    const double k_v = dt_filter_avg_ / std::clamp(p_.tau_vel_s, dt_filter_avg_, 10.0);
    const double k_p = dt_filter_avg_ / std::clamp(p_.tau_pos_s, dt_filter_avg_, 10.0);
    const Vec<3> e_v = x_d.template get<kVel>() - delayed.v_n;
    const Vec<3> e_p = x_d.template get<kPos>() - delayed.p_n;
    tracking_ = {dtheta.norm(), e_v.norm(), e_p.norm(), true};
    vel_integ_ += e_v;
    pos_integ_ += e_p;
    const Vec<3> dv = e_v * k_v + vel_integ_ * (k_v * k_v * 0.1);
    const Vec<3> dp = e_p * k_p + pos_integ_ * (k_p * k_p * 0.1);
    for (std::size_t i = 0; i < history_.size(); ++i) {
      history_[i].v_n += dv;
      history_[i].p_n += dp;
    }
    out_.v_n += dv;  // the newest history entry is a copy of out_
    out_.p_n += dp;
    return true;
  }

  const NavOutput& output() const { return out_; }
  const OutputTracking& tracking() const { return tracking_; }
  std::size_t history_size() const { return history_.size(); }
  const OutputPredictorParams& params() const { return p_; }

 private:
  OutputPredictorParams p_;
  InsMechanisation mech_;
  NavOutput out_;
  RingBuffer<NavOutput, kHistory> history_;
  Vec<3> b_g_ = Vec<3>::Zero(), b_a_ = Vec<3>::Zero();
  Vec<3> delta_angle_corr_ = Vec<3>::Zero();  ///< rad per IMU sample, held between corrections
  Vec<3> vel_integ_ = Vec<3>::Zero(), pos_integ_ = Vec<3>::Zero();
  double dt_imu_avg_ = 0.0, dt_filter_avg_ = 0.0;
  OutputTracking tracking_;
};

}  // namespace uavkf::nav
