#pragma once
// Actuator faults of a quadrotor: each rotor's effectiveness γᵢ (its thrust and torque over
// the healthy rotor's at the same speed: 1 healthy, 0.7 a 30% loss of effectiveness) estimated
// from the IMU and the rotor speeds (ESC telemetry), the survey's [30] (Moghadam & Caliskan
// 2015, two-stage KF) and [35] (Zhong et al. 2018, adaptive augmented-state KF).
//
// Model, on the IMU's intervals (the controller's model of the vehicle: mass m, thrust and
// torque coefficients k_T, k_Q, inertia J, rotor positions rᵢ and spin signs sᵢ):
//   ω_k+1 = ω_k + Δt J⁻¹ (M(w) γ − ω_k × J ω_k),   M(w)ᵢ = rᵢ × (−k_T wᵢ² e_z) + sᵢ k_Q wᵢ² e_z
//   gyro  = ω + v_g,   accel_z = −(k_T/m) Σ γᵢ wᵢ² + v_a
// with the torque at the rotor speeds of the boundary between two IMU intervals (the gyro is
// each interval's mean rate) and the thrust at the accelerometer's interval's middle. The
// three angular accelerations and the vertical specific force are four equations in the four
// γᵢ: the X mixer scaled by wᵢ², invertible at any speeds above zero. Left out: the
// accelerometer's bias (a turn-on bias b moves every γᵢ by about b/g together, which is why
// the isolation below judges a rotor against the others), the vertical drag (zero in hover),
// the rotors' gyroscopic torques; the rate process noise stands for them.
//
// Two estimators of the same model:
//   TwoStage           filters/two_stage_kf.hpp: ω the bias-free state, γ the bias (a random
//                      walk): the optimal two-stage KF of [30].
//   AdaptiveAugmented  the augmented-state EKF on [ω; γ] with an adaptive fading factor on
//                      γ's block (filters/adaptive/fading_memory.hpp's AdaptiveFading, the
//                      covariance's γ rows and columns scaled by √λ): when the innovations
//                      outgrow their covariance (a fault), γ's covariance opens and the estimate
//                      moves at once; in steady flight λ stays near 1 ([35]'s adaptive
//                      forgetting of the fault parameters, after Kim, Lee & Park 2006).
//                      AdaptiveFading's rule assumes all of Pzz scales with λ; with γ's block
//                      alone faded only part of it does, so λ overshoots what a full fading
//                      would need — an approximation that errs towards opening γ's covariance.
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "uavkf/core/status.hpp"
#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/filters/adaptive/fading_memory.hpp"
#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/two_stage_kf.hpp"

namespace uavkf::fdi {

/// What the estimator knows of the vehicle.
struct RotorCraft {
  double mass_kg = 1.5;
  double thrust_coefficient = 5e-6;                ///< k_T, N/(rad/s)²
  double torque_coefficient = 1e-7;                ///< k_Q, N·m/(rad/s)²
  Vec<3> inertia_kgm2 = Vec<3>(0.03, 0.03, 0.05);  ///< principal, body axes
  std::array<Vec<3>, 4> rotor_b{};                 ///< rotor positions, FRD, m
  std::array<double, 4> spin{};                    ///< +1: the rotor's reaction torque along +z_b
};

struct RotorEffectivenessNoise {
  double gyro_sigma_radps = 0.002;   ///< per IMU sample
  double accel_sigma_mps2 = 0.05;    ///< per IMU sample, vertical axis
  double rate_process_sigma = 0.05;  ///< rad/s/√s: what the rigid-body model leaves out
  double effectiveness_walk = 0.05;  ///< 1/√s: how fast γ may drift (random walk)
  double initial_sigma = 0.1;        ///< prior σ of each γ (prior mean 1: healthy)
  double fading_forgetting = 0.7;    ///< AdaptiveAugmented: forgetting of the innovation covariance
  double fading_max = 1e4;           ///< AdaptiveAugmented: the fading factor's cap
};

enum class RotorEffectivenessMethod { TwoStage, AdaptiveAugmented };

struct RotorEffectivenessSample {
  double t_s;
  Vec<4> effectiveness;
  Mat<4, 4> covariance;
  double nis;  ///< of the update at t_s (dof 4)
  Vec<4> sigma() const { return covariance.diagonal().cwiseSqrt(); }
};

/// The augmented state [ω (3); γ (4)] over one IMU interval, for the EKF: the rotor speeds²
/// at the interval's start are set before each prediction.
struct RotorAugmentedProcess {
  using State = Vec<7>;
  Mat<3, 4> torque_per_effectiveness = Mat<3, 4>::Zero();  ///< M(w), N·m
  Vec<3> inertia_kgm2 = Vec<3>::Ones();
  double rate_q = 0.0, effectiveness_q = 0.0;  ///< variances per second

  State operator()(const State& x, double dt, Mat<7, 7>* J = nullptr) const;
  Mat<7, 7> Q(double dt) const;
};

/// gyro (3) and the vertical specific force (1) of the augmented state.
struct RotorAugmentedMeasurement {
  static constexpr int kDim = 4;
  Vec<4> thrust_row = Vec<4>::Zero();  ///< ∂accel_z/∂γ = −(k_T/m) wᵢ²
  Vec<4> operator()(const Vec<7>& x, Mat<4, 7>* J = nullptr) const;
};

/// One estimator, stepped per IMU sample; fixed-size, no allocation.
class RotorEffectivenessEstimator {
 public:
  RotorEffectivenessEstimator(const RotorCraft& craft, const RotorEffectivenessNoise& noise,
                              RotorEffectivenessMethod method);

  /// The IMU sample ending an interval dt, the rotor speeds at its start (the torque of the
  /// rate change) and at its middle (the thrust of its specific force). The first sample only
  /// starts the rates. InvalidInput (estimate untouched) for a non-finite sample or speeds, or
  /// dt ≤ 0; NumericalFailure when a covariance stops being positive definite.
  Status step(const ImuSample& imu, const Vec<4>& speed_at_start, const Vec<4>& speed_at_middle);

  Vec<4> effectiveness() const;
  Mat<4, 4> covariance() const;
  double nis() const { return nis_; }
  /// AdaptiveAugmented: the fading factor the next prediction applies (1 for TwoStage).
  double fading_factor() const;

 private:
  Mat<3, 4> torque_matrix(const Vec<4>& speed) const;
  Vec<4> thrust_row(const Vec<4>& speed) const;

  RotorCraft craft_;
  RotorEffectivenessNoise noise_;
  RotorEffectivenessMethod method_;
  bool started_ = false;
  double nis_ = 0.0;
  TwoStageBelief<3, 4> two_stage_;
  Ekf<RotorAugmentedProcess> ekf_;
  Gaussian<Vec<7>> augmented_;
  AdaptiveFading<4> fading_;
};

/// The motors' speeds at t, linear between samples (held beyond the ends); times asked must
/// not go back. Online, where the stream grows between calls, a track is made per call from
/// the index the previous one reached (`start`, index()), so none outlives the stream.
class RotorSpeedTrack {
 public:
  explicit RotorSpeedTrack(const std::vector<MotorSample>& motors, std::size_t start = 0)
      : m_(motors), i_(start) {}
  /// Needs at least one sample.
  Vec<4> at(double t);
  std::size_t index() const { return i_; }

 private:
  const std::vector<MotorSample>& m_;
  std::size_t i_;
};

/// The estimator over a log's IMU samples, the rotor speeds interpolated linearly between the
/// motor samples (speed_radps, the ESC telemetry); a history row every `history_period_s`
/// (0: every sample). Throws std::invalid_argument for a log without IMU or motor samples;
/// samples refused by the estimator are counted in `skipped`.
std::vector<RotorEffectivenessSample> estimate_rotor_effectiveness(
    const FlightLog& log, const RotorCraft& craft, const RotorEffectivenessNoise& noise,
    RotorEffectivenessMethod method, double history_period_s = 0.0, std::size_t* skipped = nullptr);

/// A rotor declared faulty: its effectiveness below the mean of the other three by more than
/// `loss`, and by more than `sigma_factor` times the difference's σ (from the estimate's
/// covariance: σ² = aᵀ P a, a = e_i − (1 − e_i)/3), for `confirm_s`
/// (judging a rotor against the others takes out what moves them together: the
/// accelerometer's bias, a battery sag). One alarm per episode; a rotor's episode ends when
/// its deficit falls back under half the loss.
struct RotorIsolationOptions {
  double loss = 0.15;
  double sigma_factor = 3.0;
  double confirm_s = 0.1;
};

struct RotorFaultAlarm {
  double t_s;      ///< when the alarm was confirmed
  double end_s;    ///< when the episode ended (+inf: still on at the history's end)
  int rotor;       ///< 0..3
  double deficit;  ///< the rotor's effectiveness below the others' mean when confirmed
};

/// The isolation one estimate at a time (online: fault-tolerant flight, control/).
class RotorFaultIsolator {
 public:
  explicit RotorFaultIsolator(RotorIsolationOptions options = {}) : options_(options) {
    over_since_.fill(NAN);
    open_.fill(-1);
  }
  /// The next estimate, in time order: confirms or ends alarms (alarms()).
  void step(const RotorEffectivenessSample& estimate);
  /// Every alarm so far, in order of confirmation.
  const std::vector<RotorFaultAlarm>& alarms() const { return alarms_; }

 private:
  RotorIsolationOptions options_;
  std::vector<RotorFaultAlarm> alarms_;
  std::array<double, 4> over_since_;
  std::array<int, 4> open_;  // the rotor's alarm in alarms_, −1 when none is on
};

/// The whole history through a RotorFaultIsolator.
std::vector<RotorFaultAlarm> isolate_rotor_faults(const std::vector<RotorEffectivenessSample>& history,
                                                  const RotorIsolationOptions& options = {});

}  // namespace uavkf::fdi
