#pragma once
// The strapdown mechanisation of the error-state INS (nav/ins/state_layout.hpp): the
// mechanisation of Groves, Principles of GNSS, Inertial, and Multisensor Integrated
// Navigation Systems, 2nd ed., sec. 5.4, in a flat local NED frame: no Earth rate or
// transport rate, gravity constant — right for UAV ranges and consumer gyros, whose noise is
// far above 15°/h. The optional states (magnetic fields, wind) random-walk.
#include <cmath>

#include <Eigen/Geometry>

#include "uavkf/core/so3.hpp"
#include "uavkf/nav/ins/state_layout.hpp"

namespace uavkf::nav {

/// Strapdown mechanisation from one IMU sample's delta angle dθ and delta velocity dv over dt:
///   q' = q ⊗ Exp(dθ − b_g dt),  f = dv/dt − b_a (specific force, body),
///   v' = v + (R(q̄) f + g) dt,   p' = p + v dt + ½ (R(q̄) f + g) dt²,
/// with R(q̄) the attitude at mid-interval (second-order in the rotation over the sample).
/// Error state (first order; R = R(q̄), E = Exp(θ/2)):
///   δp' = δp + δv dt + ½ dt (δv' − δv)
///   δv' = δv − R[f]× Eᵀ dt δθ + R[f]× Jr(θ/2) ½dt² δb_g − R dt δb_a
///   δθ' = Exp(ω dt)ᵀ δθ − Jr(ω dt) dt δb_g,   biases: random walks.
///   the optional magnetic-field and wind states: random walks too.
template <InsStateLayout S>
struct BasicInsMechanisation {
  using State = S;
  static constexpr int N = kDof<S>;
  /// F's rows below the attitude are the identity's (the biases and the optional states are
  /// random walks), so the EKF's F P Fᵀ multiplies by its first 9 rows only
  /// (filters/prediction.hpp).
  static constexpr int kDynamicDof = kGyroBias.offset;
  Vec<3> delta_angle = Vec<3>::Zero();     ///< rad over dt
  Vec<3> delta_velocity = Vec<3>::Zero();  ///< m/s over dt
  double gravity_mps2 = 9.80665;
  double gyro_noise_density = 1e-4;       ///< rad/s/√Hz
  double accel_noise_density = 2e-3;      ///< m/s²/√Hz
  double gyro_bias_random_walk = 3e-5;    ///< rad/s²/√Hz
  double accel_bias_random_walk = 4e-4;   ///< m/s³/√Hz
  double baro_bias_random_walk = 0.01;    ///< m/√s
  double earth_field_random_walk = 1e-4;  ///< gauss/√s (InsMagWindState)
  double body_field_random_walk = 1e-5;   ///< gauss/√s
  double wind_random_walk = 0.1;          ///< m/s/√s

  State operator()(const State& x, double dt, Mat<N, N>* F = nullptr) const {
    const Eigen::Quaterniond& q = x.template get<kAtt>();
    const Vec<3> theta = delta_angle - x.template get<kGyroBias>() * dt;
    const Eigen::Quaterniond dq = so3::exp<double>(theta);
    const Eigen::Quaterniond dq_half = so3::exp<double>(Vec<3>(0.5 * theta));
    const Eigen::Quaterniond q_mid = q * dq_half;
    const Mat<3, 3> R = q_mid.toRotationMatrix();
    const Vec<3> f = delta_velocity / dt - x.template get<kAccelBias>();
    const Vec<3> a_n = R * f + Vec<3>(0.0, 0.0, gravity_mps2);
    if (F) {
      F->setIdentity();
      // R(q̄) = R(q) Exp(θ/2): an attitude error δθ reaches it as Exp(θ/2)ᵀ δθ, a gyro-bias
      // error as −Jr(θ/2) dt/2 δb_g.
      const Mat<3, 3> Rf = R * so3::hat<double>(f);
      const Mat<3, 3> dv_dtheta = -Rf * dq_half.toRotationMatrix().transpose() * dt;
      const Mat<3, 3> dv_dbg = Rf * so3::right_jacobian(Vec<3>(0.5 * theta)) * (0.5 * dt * dt);
      F->template block<3, 3>(kPos.offset, kVel.offset) = Mat<3, 3>::Identity() * dt;
      F->template block<3, 3>(kPos.offset, kAtt.offset) = 0.5 * dv_dtheta * dt;
      F->template block<3, 3>(kPos.offset, kGyroBias.offset) = 0.5 * dv_dbg * dt;
      F->template block<3, 3>(kPos.offset, kAccelBias.offset) = -0.5 * R * dt * dt;
      F->template block<3, 3>(kVel.offset, kAtt.offset) = dv_dtheta;
      F->template block<3, 3>(kVel.offset, kGyroBias.offset) = dv_dbg;
      F->template block<3, 3>(kVel.offset, kAccelBias.offset) = -R * dt;
      F->template block<3, 3>(kAtt.offset, kAtt.offset) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(kAtt.offset, kGyroBias.offset) = -so3::right_jacobian(theta) * dt;
    }
    State y = x;
    y.template get<kPos>() = x.template get<kPos>() + x.template get<kVel>() * dt + 0.5 * a_n * dt * dt;
    y.template get<kVel>() = x.template get<kVel>() + a_n * dt;
    y.template get<kAtt>() = (q * dq).normalized();
    return y;
  }

  Mat<N, N> Q(double dt) const {
    Mat<N, N> q = Mat<N, N>::Zero();
    auto random_walk = [&](int index, int size, double density) {
      q.block(index, index, size, size).diagonal().setConstant(density * density * dt);
    };
    // White accelerometer noise is isotropic, so R σ² Rᵀ = σ² I in the world frame.
    random_walk(kVel.offset, 3, accel_noise_density);
    random_walk(kAtt.offset, 3, gyro_noise_density);
    random_walk(kGyroBias.offset, 3, gyro_bias_random_walk);
    random_walk(kAccelBias.offset, 3, accel_bias_random_walk);
    random_walk(kBaroBias.offset, 1, baro_bias_random_walk);
    if constexpr (kHasMagWind<S>) {
      random_walk(kEarthField.offset, 3, earth_field_random_walk);
      random_walk(kBodyField.offset, 3, body_field_random_walk);
      random_walk(kWind.offset, 2, wind_random_walk);
    }
    return q;
  }
};

using InsMechanisation = BasicInsMechanisation<InsState>;
using InsMagWindMechanisation = BasicInsMechanisation<InsMagWindState>;

}  // namespace uavkf::nav
