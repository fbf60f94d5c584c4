#pragma once
// A Kalman AHRS: attitude and gyro bias from gyro + accelerometer (6D) and magnetometer (9D).
// KalmanAhrs<Ekf<GyroAttitudeModel>> is the multiplicative EKF (AttitudeMekf),
// KalmanAhrs<Ukf<GyroAttitudeModel>> the UKF on the quaternion manifold (AttitudeUkf): one
// estimator, the filter a strategy (the models are in nav/attitude_models.hpp).
//
// What it does around the filter, per sample:
//   - gyro: drives the prediction over the sample's own dt (dropped samples and irregular
//     steps are just longer or shorter dt);
//   - accelerometer: the specific force against gravity, the vehicle's acceleration counted as
//     noise of σ = accel_sigma_mps2 (see GravitySpecificForce for why neither normalised nor
//     down-weighted by |a|), and a chi-square gate against shocks (taps, impacts); the gate's
//     lock-out recovery reopens it after 10 rejections in a row, so sustained acceleration is
//     left to the large σ, which averages it out;
//   - magnetometer: heading only (a Schmidt update: tilt is considered, never moved, see
//     nav/heading_update.hpp), the same linear model for either filter (OutsideValidity for
//     a vertical field); the field's norm
//     and dip are learned while they are steady and a sample off either by more than the
//     tolerance is a disturbance: heading is then held on the gyro until the field has been
//     clean for `mag_min_clean_s`; a change lasting longer than `mag_new_field_after_s` is
//     taken as the new local field (the disturbance logic of Laidig & Seel 2023, VQF,
//     Information Fusion 91, sec. 3.4);
//   - rest (nav/rest_detector.hpp): low-passed gyro and accelerometer steady for
//     `rest_time_s` → the gyro reads its bias.
// Bad input (NaN, Inf, dt ≤ 0) is refused with InvalidInput and the state left untouched.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/robust/chi_square_gate.hpp"
#include "uavkf/filters/ukf.hpp"
#include "uavkf/nav/attitude_models.hpp"
#include "uavkf/nav/heading_update.hpp"
#include "uavkf/nav/rest_detector.hpp"

namespace uavkf::nav {

/// One common parameter set for every trial and vehicle (chosen on the ten shared BROAD trials,
/// see README); units in the names. The accelerometer and heading σ are "how much the
/// vehicle's own motion and the room's field mislead", far above the sensors' white noise.
struct KalmanAhrsParams {
  double gyro_noise_density = 0.004;    ///< rad/s/√Hz
  double gyro_bias_random_walk = 2e-5;  ///< rad/s²/√Hz
  double initial_bias_sigma_radps = 0.01;
  double initial_tilt_sigma_rad = 0.1;     ///< after levelling on one accelerometer sample
  double initial_heading_sigma_rad = 0.2;  ///< after one magnetometer sample (π without)
  double accel_sigma_mps2 = 6.0;           ///< vibration and motion, not the sensor's white noise
  double accel_gate_probability = 0.9999;  ///< χ² quantile of the accelerometer gate
  double gravity_mps2 = 9.81;
  double heading_sigma_rad = 1.0;   ///< σ of one magnetometer heading (the room's field, not noise)
  double mag_norm_tolerance = 0.1;  ///< relative
  double mag_dip_tolerance_rad = 10.0 * std::numbers::pi / 180.0;
  double mag_reference_time_constant_s = 20.0;  ///< learning the norm and dip
  double mag_new_field_after_s = 30.0;          ///< a disturbance lasting this long is the new field
  double mag_min_clean_s = 0.5;                 ///< clean field needed before heading is fused again
  double declination_rad = 0.0;                 ///< 0: heading relative to magnetic north
  double rest_gyro_radps = 2.0 * std::numbers::pi / 180.0;
  double rest_accel_mps2 = 0.5;
  double rest_time_s = 1.5;
  double rest_filter_time_constant_s = 0.5;
};

/// What one sample did (failure is a value). `accel`/`mag`: nullopt when not used (a zero
/// accelerometer, no magnetometer sample); GatedOut for a rejected shock or a magnetic
/// disturbance (heading held on the gyro).
struct AhrsUpdate {
  Status status = Status::InvalidInput;  ///< InvalidInput: refused, state untouched
  std::optional<Status> accel;
  std::optional<Status> mag;
  bool at_rest = false;
};

template <class Filter>
class KalmanAhrs {
 public:
  using Belief = Gaussian<AttitudeState>;

  explicit KalmanAhrs(KalmanAhrsParams p = {})
      : p_(p),
        filter_(GyroAttitudeModel{.gyro_noise_density = p.gyro_noise_density,
                                  .bias_random_walk = p.gyro_bias_random_walk}),
        accel_gate_(GateOptions{.probability = p.accel_gate_probability}),
        rest_(RestDetectorParams{.gyro_radps = p.rest_gyro_radps,
                                 .accel_mps2 = p.rest_accel_mps2,
                                 .time_s = p.rest_time_s,
                                 .filter_time_constant_s = p.rest_filter_time_constant_s,
                                 .gyro_noise_density = p.gyro_noise_density}) {}

  /// One sample: gyro (rad/s), accelerometer (m/s²), magnetometer (any unit; nullptr for 6D
  /// or a missing sample), dt since the previous sample (s; > 0 after the first sample).
  AhrsUpdate update(const Vec3& gyro, const Vec3& accel, const Vec3* mag, double dt);

  const Quat& attitude() const { return b_.mean.template get<0>(); }
  const Vec3& gyro_bias() const { return b_.mean.template get<1>(); }
  const Belief& belief() const { return b_; }
  bool initialised() const { return initialised_; }
  bool at_rest() const { return rest_.at_rest(); }
  bool magnetic_disturbance() const { return mag_disturbed_; }

 private:
  // Levelling from the accelerometer and heading from the magnetometer (TRIAD).
  Status initialise(const Vec3& accel, const Vec3* mag) {
    const std::optional<Quat> q = attitude_from_accel_mag(accel, mag, p_.declination_rad);
    if (!q) return Status::InvalidInput;
    b_.mean = AttitudeState(*q, Vec3::Zero());
    const double heading_sigma = mag ? p_.initial_heading_sigma_rad : std::numbers::pi;
    const double tilt_var = p_.initial_tilt_sigma_rad * p_.initial_tilt_sigma_rad;
    b_.cov.setZero();
    b_.cov.template topLeftCorner<3, 3>() = Mat<3, 3>::Identity() * tilt_var;
    const Vec3 down_b = attitude().conjugate() * Vec3::UnitZ();  // heading is about the vertical
    b_.cov.template topLeftCorner<3, 3>() +=
        (heading_sigma * heading_sigma - tilt_var) * down_b * down_b.transpose();
    b_.cov.template bottomRightCorner<3, 3>() =
        Mat<3, 3>::Identity() * p_.initial_bias_sigma_radps * p_.initial_bias_sigma_radps;
    initialised_ = true;
    return Status::Accepted;
  }

  std::optional<Status> update_accel(const Vec3& accel) {
    if (accel.norm() < 1e-6) return std::nullopt;  // free fall or a dead sensor: no gravity reference
    const Mat<3, 3> R = Mat<3, 3>::Identity() * (p_.accel_sigma_mps2 * p_.accel_sigma_mps2);
    return filter_.update(b_, GravitySpecificForce{p_.gravity_mps2}, accel, R, accel_gate_).status;
  }

  // dt: the time since the previous magnetometer sample (the timers run on the field's clock).
  std::optional<Status> update_mag(const Vec3& mag, double dt) {
    const double norm = mag.norm();
    if (norm < 1e-12) return std::nullopt;
    const Vec3 m_n = attitude() * mag;
    const double dip = std::asin(std::clamp(m_n.z() / norm, -1.0, 1.0));
    if (!mag_reference_) {
      mag_norm_ = norm;
      mag_dip_ = dip;
      mag_reference_ = true;
    }
    const bool off = std::abs(norm - mag_norm_) > p_.mag_norm_tolerance * mag_norm_ ||
                     std::abs(dip - mag_dip_) > p_.mag_dip_tolerance_rad;
    if (off) {
      clean_for_s_ = 0.0;
      disturbed_for_s_ += dt;
      mag_disturbed_ = true;
      if (disturbed_for_s_ < p_.mag_new_field_after_s) return Status::GatedOut;
      mag_norm_ = norm;  // a lasting change is the new local field
      mag_dip_ = dip;
    }
    disturbed_for_s_ = 0.0;
    clean_for_s_ += dt;
    if (mag_disturbed_ && clean_for_s_ < p_.mag_min_clean_s && !off) return Status::GatedOut;
    mag_disturbed_ = false;
    const double a = std::min(1.0, dt / p_.mag_reference_time_constant_s);
    mag_norm_ += a * (norm - mag_norm_);
    mag_dip_ += a * (dip - mag_dip_);
    const HeadingObservation o = observe_heading(attitude(), mag, p_.declination_rad);
    if (!std::isfinite(o.innovation)) return Status::OutsideValidity;  // a vertical field
    const Mat<1, 1> R{p_.heading_sigma_rad * p_.heading_sigma_rad};
    return filter_
        .update(b_, HeadingCorrection<AttitudeState>{b_.mean, o.J}, Vec<1>(o.innovation), R,
                Consider{Standard{}, HeadingGain<AttitudeState>{o.heading_axis_b}})
        .status;
  }

  KalmanAhrsParams p_;
  Filter filter_;
  ChiSquareGate accel_gate_;
  Belief b_{AttitudeState(Quat::Identity(), Vec3::Zero()), Mat<6, 6>::Identity()};
  bool initialised_ = false;
  bool mag_reference_ = false, mag_disturbed_ = false;
  double mag_norm_ = 0.0, mag_dip_ = 0.0, disturbed_for_s_ = 0.0, clean_for_s_ = 0.0;
  double since_mag_s_ = 0.0;
  RestDetector rest_;
};

// Out of the class, not inline: the library compiles the two filters' once
// (src/nav/kalman_ahrs.cpp) and programs link them; build against the library with the Eigen
// settings and instruction set it was built with (as for any compiled Eigen code).
template <class Filter>
AhrsUpdate KalmanAhrs<Filter>::update(const Vec3& gyro, const Vec3& accel, const Vec3* mag, double dt) {
  AhrsUpdate r;
  if (!gyro.allFinite() || !accel.allFinite() || (mag && !mag->allFinite()) || !std::isfinite(dt) ||
      dt < 0.0 || (initialised_ && dt == 0.0))
    return r;
  if (!initialised_) {
    r.status = initialise(accel, mag);
    return r;
  }
  filter_.model.omega_measured = gyro;
  r.status = filter_.predict(b_, dt);
  if (r.status != Status::Accepted) return r;
  since_mag_s_ += dt;
  r.at_rest = rest_.update(gyro, accel, dt);
  if (r.at_rest)  // ungated; a failure leaves the belief as it was
    static_cast<void>(
        filter_.update(b_, GyroAtRest{}, gyro,
                       Mat<3, 3>::Identity() * (p_.gyro_noise_density * p_.gyro_noise_density / dt)));
  r.accel = update_accel(accel);
  if (mag) {
    r.mag = update_mag(*mag, since_mag_s_);
    since_mag_s_ = 0.0;
  }
  return r;
}

using AttitudeMekf = KalmanAhrs<Ekf<GyroAttitudeModel>>;
using AttitudeUkf = KalmanAhrs<Ukf<GyroAttitudeModel>>;

extern template class KalmanAhrs<Ekf<GyroAttitudeModel>>;
extern template class KalmanAhrs<Ukf<GyroAttitudeModel>>;

}  // namespace uavkf::nav
