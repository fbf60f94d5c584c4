#pragma once
// The models of the error-state INS: x = (p_n, v_n, q_nb, b_g, b_a, b_baro) on
// R³ × R³ × SO(3) × R³ × R³ × R, body-frame attitude error q = q̂ ⊗ Exp(δθ), 16 error states
// (Solà 2017, arXiv:1711.02508, sec. 5 and 7; the mechanisation of Groves, Principles of
// GNSS, Inertial, and Multisensor Integrated Navigation Systems, 2nd ed., sec. 5.4, in a
// flat local NED frame: no Earth rate or transport rate, gravity constant — right for UAV
// ranges and consumer gyros, whose noise is far above 15°/h).
//
// Optionally with the Earth's magnetic field m_n (NED), the magnetometer's body-frame bias
// m_b (hard iron) and the horizontal wind w_ne: PX4 EKF2's 24-state layout (its 23 error
// states and our barometer bias). The extra states random-walk; the models below are written
// once for both layouts (InsStateLayout), the leading parts at the same offsets.
#include <cmath>
#include <concepts>

#include <Eigen/Geometry>

#include "uavkf/core/product.hpp"
#include "uavkf/core/so3.hpp"

namespace uavkf::nav {

using InsState = Product<Vec<3>, Vec<3>, Eigen::Quaterniond, Vec<3>, Vec<3>, Vec<1>>;
using InsMagWindState =
    Product<Vec<3>, Vec<3>, Eigen::Quaterniond, Vec<3>, Vec<3>, Vec<1>, Vec<3>, Vec<3>, Vec<2>>;
inline constexpr int kInsDof = kDof<InsState>;                ///< 16
inline constexpr int kInsMagWindDof = kDof<InsMagWindState>;  ///< 24
enum InsPart : std::size_t {
  kPos = 0, kVel = 1, kAtt = 2, kGyroBias = 3, kAccelBias = 4, kBaroBias = 5,
  kEarthField = 6, kBodyField = 7, kWind = 8  // InsMagWindState only
};
inline constexpr int kPosIdx = InsState::offset<kPos>, kVelIdx = InsState::offset<kVel>,
                     kAttIdx = InsState::offset<kAtt>, kBgIdx = InsState::offset<kGyroBias>,
                     kBaIdx = InsState::offset<kAccelBias>, kBbIdx = InsState::offset<kBaroBias>;
inline constexpr int kEarthFieldIdx = InsMagWindState::offset<kEarthField>,
                     kBodyFieldIdx = InsMagWindState::offset<kBodyField>,
                     kWindIdx = InsMagWindState::offset<kWind>;
static_assert(InsMagWindState::offset<kBaroBias> == kBbIdx && kEarthFieldIdx == kInsDof,
              "the optional states follow the 16 of InsState");

/// The two INS state layouts; every INS model is written for both.
template <class S>
concept InsStateLayout = std::same_as<S, InsState> || std::same_as<S, InsMagWindState>;
template <class S> inline constexpr bool kHasMagWind = std::same_as<S, InsMagWindState>;

/// Strapdown mechanisation from one IMU sample's delta angle dθ and delta velocity dv over dt:
///   q' = q ⊗ Exp(dθ − b_g dt),  f = dv/dt − b_a (specific force, body),
///   v' = v + (R(q̄) f + g) dt,   p' = p + v dt + ½ (R(q̄) f + g) dt²,
/// with R(q̄) the attitude at mid-interval (second-order in the rotation over the sample).
/// Error state (first order; R = R(q̄), E = Exp(θ/2)):
///   δp' = δp + δv dt + ½ dt (δv' − δv)
///   δv' = δv − R[f]× Eᵀ dt δθ + R[f]× Jr(θ/2) ½dt² δb_g − R dt δb_a
///   δθ' = Exp(ω dt)ᵀ δθ − Jr(ω dt) dt δb_g,   biases: random walks.
///   the optional magnetic-field and wind states: random walks too.
template <InsStateLayout S> struct BasicInsMechanisation {
  using State = S;
  static constexpr int N = kDof<S>;
  /// F's rows below the attitude are the identity's (the biases and the optional states are
  /// random walks), so the EKF's F P Fᵀ multiplies by its first 9 rows only
  /// (filters/prediction.hpp).
  static constexpr int kDynamicDof = kBgIdx;
  Vec<3> delta_angle = Vec<3>::Zero();     ///< rad over dt
  Vec<3> delta_velocity = Vec<3>::Zero();  ///< m/s over dt
  double gravity_mps2 = 9.80665;
  double gyro_noise_density = 1e-4;        ///< rad/s/√Hz
  double accel_noise_density = 2e-3;       ///< m/s²/√Hz
  double gyro_bias_random_walk = 3e-5;     ///< rad/s²/√Hz
  double accel_bias_random_walk = 4e-4;    ///< m/s³/√Hz
  double baro_bias_random_walk = 0.01;     ///< m/√s
  double earth_field_random_walk = 1e-4;   ///< gauss/√s (InsMagWindState)
  double body_field_random_walk = 1e-5;    ///< gauss/√s
  double wind_random_walk = 0.1;           ///< m/s/√s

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
      F->template block<3, 3>(kPosIdx, kVelIdx) = Mat<3, 3>::Identity() * dt;
      F->template block<3, 3>(kPosIdx, kAttIdx) = 0.5 * dv_dtheta * dt;
      F->template block<3, 3>(kPosIdx, kBgIdx) = 0.5 * dv_dbg * dt;
      F->template block<3, 3>(kPosIdx, kBaIdx) = -0.5 * R * dt * dt;
      F->template block<3, 3>(kVelIdx, kAttIdx) = dv_dtheta;
      F->template block<3, 3>(kVelIdx, kBgIdx) = dv_dbg;
      F->template block<3, 3>(kVelIdx, kBaIdx) = -R * dt;
      F->template block<3, 3>(kAttIdx, kAttIdx) = dq.toRotationMatrix().transpose();
      F->template block<3, 3>(kAttIdx, kBgIdx) = -so3::right_jacobian(theta) * dt;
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
    random_walk(kVelIdx, 3, accel_noise_density);
    random_walk(kAttIdx, 3, gyro_noise_density);
    random_walk(kBgIdx, 3, gyro_bias_random_walk);
    random_walk(kBaIdx, 3, accel_bias_random_walk);
    random_walk(kBbIdx, 1, baro_bias_random_walk);
    if constexpr (kHasMagWind<S>) {
      random_walk(kEarthFieldIdx, 3, earth_field_random_walk);
      random_walk(kBodyFieldIdx, 3, body_field_random_walk);
      random_walk(kWindIdx, 2, wind_random_walk);
    }
    return q;
  }
};

using InsMechanisation = BasicInsMechanisation<InsState>;
using InsMagWindMechanisation = BasicInsMechanisation<InsMagWindState>;

/// GNSS position at the antenna, lever arm l_b from the IMU: h = p + R(q) l_b.
struct GnssPosition {
  static constexpr int kDim = 3;
  Vec<3> lever_arm_b = Vec<3>::Zero();
  template <InsStateLayout S> Vec<3> operator()(const S& x, Mat<3, kDof<S>>* H = nullptr) const {
    const Mat<3, 3> R = x.template get<kAtt>().toRotationMatrix();
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, kPosIdx).setIdentity();
      H->template block<3, 3>(0, kAttIdx) = -R * so3::hat<double>(lever_arm_b);
    }
    return x.template get<kPos>() + R * lever_arm_b;
  }
};

/// GNSS velocity at the antenna: h = v + R(q) (ω × l_b), ω the bias-corrected body rate.
struct GnssVelocity {
  static constexpr int kDim = 3;
  Vec<3> lever_arm_b = Vec<3>::Zero();
  Vec<3> omega_b = Vec<3>::Zero();
  template <InsStateLayout S> Vec<3> operator()(const S& x, Mat<3, kDof<S>>* H = nullptr) const {
    const Mat<3, 3> R = x.template get<kAtt>().toRotationMatrix();
    const Vec<3> arm_velocity = omega_b.cross(lever_arm_b);
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, kVelIdx).setIdentity();
      H->template block<3, 3>(0, kAttIdx) = -R * so3::hat<double>(arm_velocity);
    }
    return x.template get<kVel>() + R * arm_velocity;
  }
};

/// Barometric height above the origin with its slowly varying bias: h = −p_z + b_baro.
struct BaroHeight {
  static constexpr int kDim = 1;
  template <InsStateLayout S> Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    if (H) {
      H->setZero();
      (*H)(0, kPosIdx + 2) = -1.0;
      (*H)(0, kBbIdx) = 1.0;
    }
    return Vec<1>(-x.template get<kPos>().z() + x.template get<kBaroBias>()(0));
  }
};

}  // namespace uavkf::nav
