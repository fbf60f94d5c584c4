#pragma once
// Aiding measurement models on the INS state (nav/ins_models.hpp) beside GNSS and baro:
// range finder, optical flow, UWB range, zero velocity. Conventions: NED navigation frame,
// FRD body, q_nb with the body-frame error q = q̂ ⊗ Exp(δθ), so R(q) ≈ R(q̂)(I + [δθ]×).
// The ground is a horizontal plane at down-position `ground_down_m` (the simulator's flat
// terrain; no terrain state: InsFilter::fuse_range places the plane once, reset_ground()
// forgets it).
#include <cmath>

#include "uavkf/nav/ins_models.hpp"

namespace uavkf::nav {

/// The first M rows of a measurement model (GNSS horizontal position without its height).
template <class Hm, int M> struct LeadingRows {
  static constexpr int kDim = M;
  Hm model;
  template <InsStateLayout S> Vec<M> operator()(const S& x, Mat<M, kDof<S>>* H = nullptr) const {
    Mat<Hm::kDim, kDof<S>> full;
    const Vec<Hm::kDim> z = model(x, H ? &full : nullptr);
    if (H) *H = full.template topRows<M>();
    return z.template head<M>();
  }
};

/// Cosine of the tilt, R(q)₃₃ = e_zᵀ R e_z, and its gradient in δθ: e_zᵀ R [δθ]× e_z
/// = (e_z × r)ᵀ δθ with r = Rᵀ e_z the vertical in body axes.
struct TiltCosine {
  double value;
  Eigen::RowVector3d gradient;
  explicit TiltCosine(const Mat<3, 3>& R) : value(R(2, 2)) {
    const Vec<3> r = R.row(2).transpose();
    gradient = Vec<3>::UnitZ().cross(r).transpose();
  }
};

/// Range finder along the body z axis to the ground plane: h = (g − p_z) / cos(tilt).
struct RangeToGround {
  static constexpr int kDim = 1;
  double ground_down_m = 0.0;
  template <InsStateLayout S> Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    const TiltCosine c(x.template get<kAtt>().toRotationMatrix());
    const double height = ground_down_m - x.template get<kPos>().z();
    if (H) {
      H->setZero();
      (*H)(0, kPosIdx + 2) = -1.0 / c.value;
      H->template block<1, 3>(0, kAttIdx) = -height / (c.value * c.value) * c.gradient;
    }
    return Vec<1>(height / c.value);
  }
};

/// Optical flow as the ground's line-of-sight rate (rad/s) after the sensor's rotation is
/// removed, the PX4Flow model of PX4 EKF2 in its sign convention (data/flight_log.hpp):
///   h = [v_y, −v_x]_b / d,  v_b = R(q)ᵀ v_n,  d = (g − p_z) / cos(tilt) the range along z_b.
/// Jacobians: ∂v_b/∂v = Rᵀ, ∂v_b/∂δθ = [v_b]× (Rᵀ → (I − [δθ]×) Rᵀ), and 1/d = cos(tilt)/(g − p_z).
struct OpticalFlowRate {
  static constexpr int kDim = 2;
  double ground_down_m = 0.0;
  template <InsStateLayout S> Vec<2> operator()(const S& x, Mat<2, kDof<S>>* H = nullptr) const {
    const Mat<3, 3> R = x.template get<kAtt>().toRotationMatrix();
    const TiltCosine c(R);
    const double height = ground_down_m - x.template get<kPos>().z();
    const Vec<3> v_b = R.transpose() * x.template get<kVel>();
    Mat<2, 3> A;  // [v_y, −v_x] from v_b
    A << 0.0, 1.0, 0.0, -1.0, 0.0, 0.0;
    const double inv_d = c.value / height;
    const Vec<2> w = A * v_b;
    if (H) {
      H->setZero();
      H->template block<2, 3>(0, kVelIdx) = inv_d * A * R.transpose();
      H->template block<2, 3>(0, kAttIdx) = inv_d * A * so3::hat<double>(v_b) + w * c.gradient / height;
      H->col(kPosIdx + 2) = w * (c.value / (height * height));
    }
    return inv_d * w;
  }
};

/// Two-way-ranging distance from the antenna (lever arm l_b) to an anchor at a_n:
/// h = |p + R l_b − a|, ∂h/∂p = uᵀ, ∂h/∂δθ = −uᵀ R [l_b]×, u the unit line of sight.
struct UwbRange {
  static constexpr int kDim = 1;
  Vec<3> anchor_n = Vec<3>::Zero();
  Vec<3> lever_arm_b = Vec<3>::Zero();
  template <InsStateLayout S> Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    const Mat<3, 3> R = x.template get<kAtt>().toRotationMatrix();
    const Vec<3> d = x.template get<kPos>() + R * lever_arm_b - anchor_n;
    const double r = d.norm();
    if (H) {
      H->setZero();
      // At the anchor the direction is undefined: no gradient (the update then does nothing).
      if (r > 1e-9) {
        const Vec<3> u = d / r;
        H->template block<1, 3>(0, kPosIdx) = u.transpose();
        H->template block<1, 3>(0, kAttIdx) = -u.transpose() * R * so3::hat<double>(lever_arm_b);
      }
    }
    return Vec<1>(r);
  }
};

/// Zero velocity at rest (ZUPT): h = v_n.
struct ZeroVelocity {
  static constexpr int kDim = 3;
  template <InsStateLayout S> Vec<3> operator()(const S& x, Mat<3, kDof<S>>* H = nullptr) const {
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, kVelIdx).setIdentity();
    }
    return x.template get<kVel>();
  }
};

/// Three-axis magnetometer (InsMagWindState): the Earth's field in body axes plus the
/// body-frame bias, h = R(q)ᵀ m_n + b_m (PX4 EKF2's fuseMag). With Rᵀ → (I − [δθ]×) Rᵀ:
/// ∂h/∂δθ = [Rᵀ m_n]×, ∂h/∂m_n = Rᵀ, ∂h/∂b_m = I.
struct MagneticField {
  static constexpr int kDim = 3;
  Vec<3> operator()(const InsMagWindState& x, Mat<3, kInsMagWindDof>* H = nullptr) const {
    const Mat<3, 3> Rt = x.get<kAtt>().toRotationMatrix().transpose();
    const Vec<3> field_b = Rt * x.get<kEarthField>();
    if (H) {
      H->setZero();
      H->block<3, 3>(0, kAttIdx) = so3::hat<double>(field_b);
      H->block<3, 3>(0, kEarthFieldIdx) = Rt;
      H->block<3, 3>(0, kBodyFieldIdx).setIdentity();
    }
    return field_b + x.get<kBodyField>();
  }
};

/// A multirotor's accelerometer in the rotor plane reads the drag of the air moving past it
/// (InsMagWindState): thrust is along z_b, so the body x/y specific force is the momentum
/// and body drag, linear in the air-relative velocity (Mahony, Kumar & Corke 2012; PX4
/// EKF2's multirotor drag fusion, EKF2_MCOEF):
///   h = −μ P_xy Rᵀ (v − [w; 0]) + P_xy b_a,   μ = (D + k_rd Σω) / m  (1/s),
/// ∂h/∂v = −μ P Rᵀ, ∂h/∂w = μ P Rᵀ[:, 0:2], ∂h/∂δθ = −μ P [Rᵀ(v − w)]×, ∂h/∂b_a = P.
struct MultirotorDrag {
  static constexpr int kDim = 2;
  double drag_per_s = 0.15;  ///< 1/s, EKF2_MCOEF's default
  Vec<2> operator()(const InsMagWindState& x, Mat<2, kInsMagWindDof>* H = nullptr) const {
    const Mat<3, 3> Rt = x.get<kAtt>().toRotationMatrix().transpose();
    const Vec<3> air_n = x.get<kVel>() - Vec<3>(x.get<kWind>()(0), x.get<kWind>()(1), 0.0);
    const Vec<3> air_b = Rt * air_n;
    if (H) {
      H->setZero();
      H->block<2, 3>(0, kVelIdx) = -drag_per_s * Rt.topRows<2>();
      H->block<2, 2>(0, kWindIdx) = drag_per_s * Rt.topLeftCorner<2, 2>();
      H->block<2, 3>(0, kAttIdx) = -drag_per_s * so3::hat<double>(air_b).topRows<2>();
      H->block<2, 2>(0, kBaIdx).setIdentity();
    }
    return -drag_per_s * air_b.head<2>() + x.get<kAccelBias>().head<2>();
  }
};

}  // namespace uavkf::nav
