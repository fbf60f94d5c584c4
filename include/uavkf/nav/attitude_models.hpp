#pragma once
// The models of a quaternion attitude filter with gyro bias, x = (q_nb, b_g) on SO(3) × R³,
// body-frame (right) perturbations q = q̂ ⊗ Exp(δθ) — the multiplicative EKF of Markley
// (2003), "Attitude error representations for Kalman filtering", JGCD 26(2), in the error-
// state form of Solà (2017), arXiv:1711.02508, sec. 7. One set of models serves the EKF
// (analytic Jacobians below) and the UKF (sigma points through h), so the MEKF and the
// quaternion UKF are the same estimator with a different filter (nav/kalman_ahrs.hpp).
//
// World frame NED: at rest an accelerometer measures the specific force −g, i.e. up:
// f_n = (0, 0, −g). The body frame is the sensor's own.
#include <cmath>
#include <optional>

#include <Eigen/Geometry>

#include "uavkf/core/product.hpp"
#include "uavkf/core/so3.hpp"
#include "uavkf/nav/heading_update.hpp"  // observe_heading, for the INS (nav/ins_ekf.hpp)

namespace uavkf::nav {

using Quat = Eigen::Quaterniond;
using Vec3 = Vec<3>;
using AttitudeState = Product<Quat, Vec3>;  ///< q_nb, gyro bias b_g (rad/s)

/// q_{k+1} = q_k ⊗ Exp((ω_m − b_g) Δt), b_g a random walk. Error state (Solà eq. 269):
/// δθ' = Exp(θ)ᵀ δθ − Jr(θ) Δt δb,  θ = (ω_m − b̂) Δt.
struct GyroAttitudeModel {
  using State = AttitudeState;
  Vec3 omega_measured = Vec3::Zero();  ///< the gyro sample driving this step
  double gyro_noise_density = 1e-3;    ///< rad/s/√Hz (angle random walk)
  double bias_random_walk = 1e-5;      ///< rad/s²/√Hz

  State operator()(const State& x, double dt, Mat<6, 6>* F = nullptr) const {
    const Vec3 theta = (omega_measured - x.get<1>()) * dt;
    const Quat dq = so3::exp<double>(theta);
    if (F) {
      F->setIdentity();
      F->topLeftCorner<3, 3>() = dq.toRotationMatrix().transpose();
      F->topRightCorner<3, 3>() = -so3::right_jacobian(theta) * dt;
    }
    return State((x.get<0>() * dq).normalized(), x.get<1>());
  }
  Mat<6, 6> Q(double dt) const {
    Mat<6, 6> q = Mat<6, 6>::Zero();
    q.topLeftCorner<3, 3>().diagonal().setConstant(gyro_noise_density * gyro_noise_density * dt);
    q.bottomRightCorner<3, 3>().diagonal().setConstant(bias_random_walk * bias_random_walk * dt);
    return q;
  }
};

/// The attitude at rest from one accelerometer and (optionally) magnetometer sample, by
/// TRIAD (Shuster & Oh 1981): in body axes down = −a/|a|, east = down × m, north = east ×
/// down; heading relative to true north given the declination, or 0 (x_b's heading) without
/// a magnetometer. nullopt when a is zero (or m is parallel to it).
inline std::optional<Quat> attitude_from_accel_mag(const Vec3& accel, const Vec3* mag,
                                                   double declination_rad = 0.0) {
  if (!(accel.norm() > 1e-9)) return std::nullopt;
  const Vec3 down = -accel.normalized();
  Vec3 east = mag ? down.cross(*mag) : down.cross(Vec3::UnitX());
  if (!mag && east.norm() < 1e-6) east = down.cross(Vec3::UnitY());
  if (!(east.norm() > 1e-9)) return std::nullopt;
  east.normalize();
  Mat<3, 3> R_bn;  // columns: the world axes in the body
  R_bn << east.cross(down), east, down;
  const Quat q_mb = Quat(Mat<3, 3>(R_bn.transpose())).normalized();  // magnetic north
  return Quat(Eigen::AngleAxisd(mag ? declination_rad : 0.0, Vec3::UnitZ())) * q_mb;
}

/// The accelerometer as a gravity sensor: h = R_nbᵀ (0, 0, −g), compared with the raw specific
/// force, the vehicle's own acceleration being noise. Not normalised on purpose: a linear
/// acceleration is zero-mean in the world over time (its integral is the velocity change),
/// the direction a/|a| of a 5 g shake is not — normalising turns vigorous motion into a tilt
/// bias, and so does down-weighting by |a| (it keeps the samples whose acceleration happens
/// to be perpendicular to gravity). Jacobian: Exp(δ)ᵀ v ≈ v + [v]× δ.
struct GravitySpecificForce {
  static constexpr int kDim = 3;
  double gravity_mps2 = 9.81;
  Vec3 operator()(const AttitudeState& x, Mat<3, 6>* H = nullptr) const {
    const Vec3 v = x.get<0>().conjugate() * Vec3(0.0, 0.0, -gravity_mps2);
    if (H) {
      H->setZero();
      H->leftCols<3>() = so3::hat<double>(v);
    }
    return v;
  }
};

/// At rest the gyro reads its bias: h = b_g, compared with the gyro sample.
struct GyroAtRest {
  static constexpr int kDim = 3;
  Vec3 operator()(const AttitudeState& x, Mat<3, 6>* H = nullptr) const {
    if (H) {
      H->setZero();
      H->rightCols<3>().setIdentity();
    }
    return x.get<1>();
  }
};

}  // namespace uavkf::nav
