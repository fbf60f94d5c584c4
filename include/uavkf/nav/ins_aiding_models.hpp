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
  Vec<M> operator()(const InsState& x, Mat<M, kInsDof>* H = nullptr) const {
    Mat<Hm::kDim, kInsDof> full;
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
  Vec<1> operator()(const InsState& x, Mat<1, kInsDof>* H = nullptr) const {
    const TiltCosine c(x.get<kAtt>().toRotationMatrix());
    const double height = ground_down_m - x.get<kPos>().z();
    if (H) {
      H->setZero();
      (*H)(0, kPosIdx + 2) = -1.0 / c.value;
      H->block<1, 3>(0, kAttIdx) = -height / (c.value * c.value) * c.gradient;
    }
    return Vec<1>(height / c.value);
  }
};

/// Optical flow as the ground's line-of-sight rate (rad/s) after the sensor's rotation is
/// removed, the PX4Flow model of PX4 EKF2 in its sign convention (io/flight_log.hpp):
///   h = [v_y, −v_x]_b / d,  v_b = R(q)ᵀ v_n,  d = (g − p_z) / cos(tilt) the range along z_b.
/// Jacobians: ∂v_b/∂v = Rᵀ, ∂v_b/∂δθ = [v_b]× (Rᵀ → (I − [δθ]×) Rᵀ), and 1/d = cos(tilt)/(g − p_z).
struct OpticalFlowRate {
  static constexpr int kDim = 2;
  double ground_down_m = 0.0;
  Vec<2> operator()(const InsState& x, Mat<2, kInsDof>* H = nullptr) const {
    const Mat<3, 3> R = x.get<kAtt>().toRotationMatrix();
    const TiltCosine c(R);
    const double height = ground_down_m - x.get<kPos>().z();
    const Vec<3> v_b = R.transpose() * x.get<kVel>();
    Mat<2, 3> A;  // [v_y, −v_x] from v_b
    A << 0.0, 1.0, 0.0, -1.0, 0.0, 0.0;
    const double inv_d = c.value / height;
    const Vec<2> w = A * v_b;
    if (H) {
      H->setZero();
      H->block<2, 3>(0, kVelIdx) = inv_d * A * R.transpose();
      H->block<2, 3>(0, kAttIdx) = inv_d * A * so3::hat<double>(v_b) + w * c.gradient / height;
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
  Vec<1> operator()(const InsState& x, Mat<1, kInsDof>* H = nullptr) const {
    const Mat<3, 3> R = x.get<kAtt>().toRotationMatrix();
    const Vec<3> d = x.get<kPos>() + R * lever_arm_b - anchor_n;
    const double r = d.norm();
    if (H) {
      H->setZero();
      // At the anchor the direction is undefined: no gradient (the update then does nothing).
      if (r > 1e-9) {
        const Vec<3> u = d / r;
        H->block<1, 3>(0, kPosIdx) = u.transpose();
        H->block<1, 3>(0, kAttIdx) = -u.transpose() * R * so3::hat<double>(lever_arm_b);
      }
    }
    return Vec<1>(r);
  }
};

/// Zero velocity at rest (ZUPT): h = v_n.
struct ZeroVelocity {
  static constexpr int kDim = 3;
  Vec<3> operator()(const InsState& x, Mat<3, kInsDof>* H = nullptr) const {
    if (H) {
      H->setZero();
      H->block<3, 3>(0, kVelIdx).setIdentity();
    }
    return x.get<kVel>();
  }
};

}  // namespace uavkf::nav
