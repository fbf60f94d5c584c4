#pragma once
// Three-axis magnetometer (with the magnetic-field states, InsMagWindState): the field in
// body axes, three gated rows (EKF2_MAG_GATE), never reopened (as the heading). Control: the
// first usable reading after an initialisation without one places the Earth's field
// (Accepted, innovation_sigma 0: nothing fused). No disturbance logic: a local disturbance
// is gated or, if it lasts, learned by the field states.
#include <array>
#include <cmath>
#include <span>

#include "uavkf/core/so3.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// The Earth's field in body axes plus the body-frame bias, h = R(q)ᵀ m_n + b_m (PX4 EKF2's
/// fuseMag). With Rᵀ → (I − [δθ]×) Rᵀ: ∂h/∂δθ = [Rᵀ m_n]×, ∂h/∂m_n = Rᵀ, ∂h/∂b_m = I.
struct MagneticField {
  static constexpr int kDim = 3;
  Vec<3> operator()(const InsMagWindState& x, Mat<3, kInsMagWindDof>* H = nullptr) const {
    const Mat<3, 3> Rt = x.get<kAtt>().toRotationMatrix().transpose();
    const Vec<3> field_b = Rt * x.get<kEarthField>();
    if (H) {
      H->setZero();
      H->block<3, 3>(0, kAtt.offset) = so3::hat<double>(field_b);
      H->block<3, 3>(0, kEarthField.offset) = Rt;
      H->block<3, 3>(0, kBodyField.offset).setIdentity();
    }
    return field_b + x.get<kBodyField>();
  }
};

/// Noise as PX4 EKF2's (EKF2_MAG_NOISE).
struct MagFieldParams {
  double noise_gauss = 0.05;
  /// The placed field's direction: the declination's uncertainty (the World Magnetic Model's
  /// is about 0.5°); the field states then hold the heading reference as PX4's declination
  /// fusion does — a field direction as loose as its strength (6° on the 0.2-gauss
  /// horizontal field) gave the simulator's circle 1° of heading error.
  double declination_sigma_rad = 0.01;
};

class MagFieldAid {
 public:
  static constexpr std::array kChannels{"mag field"};
  static constexpr auto kStream = &FlightLog::mag;
  using Report = AidingReport<3>;

  MagFieldParams params;
  std::array<AidPolicy, 3> policy = gates<3>(3.0, 0);
  bool earth_field_placed = false;

  /// A new start: with a reading the field is placed from it, else by the first fused.
  template <class Core>
  void on_initialise(Core& ins, const Vec<3>* mag_b) {
    earth_field_placed = false;
    if (mag_b) place_earth_field(ins, *mag_b);
  }

  template <class Core>
  requires kHasMagWind<typename Core::State> Report fuse(Core& ins, const MagSample& m) {
    if (!ins.initialised() || !m.field_b_gauss.allFinite()) return {};
    if (!earth_field_placed) {
      place_earth_field(ins, m.field_b_gauss);
      return Report::not_used(Status::Accepted);
    }
    return ins.fuse_rows(MagneticField{}, m.field_b_gauss, Vec<3>::Constant(params.noise_gauss),
                         std::span(policy));
  }

 private:
  // The Earth's field from one reading z: its strength and dip as read, m = R(q̂)(z − b̂_m),
  // its horizontal direction from the declination (u; w = e_z × u across), so the field
  // states carry the heading reference rather than the current heading estimate:
  //   m_n = A m,  A = u ũᵀ + e_z e_zᵀ  (ũ the unit horizontal direction of m: A keeps |m_h|
  //   and m_z and drops the direction), δm = −R̂ [z − b̂_m]× δθ − R̂ δb_m + R̂ n.
  // Its covariance and cross-covariances follow from J = ∂m_n/∂(δθ, δb_m) — the field is
  // known only as much as the tilt and the body bias are — plus the reading's noise and the
  // declination's σ across.
  template <class Core>
  void place_earth_field(Core& ins, const Vec<3>& field_b) {
    constexpr int N = Core::N;
    auto& b = ins.mutable_belief();
    const double declination_rad = ins.params().declination_rad;
    const Mat<3, 3> R = b.mean.template get<kAtt>().toRotationMatrix();
    const Vec<3> corrected_b = field_b - b.mean.template get<kBodyField>();
    const Vec<3> m = R * corrected_b;
    const double h = m.head<2>().norm();
    const Vec<3> u(std::cos(declination_rad), std::sin(declination_rad), 0.0);
    const Vec<3> w = Vec<3>::UnitZ().cross(u);
    const Vec<3> u_read = h > 0.0 ? Vec<3>(m.x() / h, m.y() / h, 0.0) : u;
    const Mat<3, 3> A = u * u_read.transpose() + Vec<3>::UnitZ() * Vec<3>::UnitZ().transpose();
    b.mean.template get<kEarthField>() = Vec<3>(h * u.x(), h * u.y(), m.z());
    Mat<3, N> J = Mat<3, N>::Zero();  // ∂m_n/∂δx
    J.template middleCols<3>(kAtt.offset) = -A * R * so3::hat<double>(corrected_b);
    J.template middleCols<3>(kBodyField.offset) = -A * R;
    const Mat<3, N> cross = J * b.cov;  // cov(m_n, x) before the reset: m_n's own rows are not in J
    const double noise = params.noise_gauss * params.noise_gauss;
    const double across = params.declination_sigma_rad * h;
    b.cov.template middleRows<3>(kEarthField.offset) = cross;
    b.cov.template middleCols<3>(kEarthField.offset) = cross.transpose();
    b.cov.template block<3, 3>(kEarthField.offset, kEarthField.offset) =
        cross * J.transpose() + noise * A * A.transpose() + across * across * w * w.transpose();
    earth_field_placed = true;
  }
};

}  // namespace uavkf::nav
