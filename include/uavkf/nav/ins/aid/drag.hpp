#pragma once
// Multirotor drag (with the wind states, InsMagWindState): the rotor-plane specific force of
// the IMU averaged over an interval (dv/dt, x and y) against the drag of the air-relative
// velocity — what makes the wind observable without an airspeed sensor. For multirotors in
// flight only (on the ground the rotor-plane force is not drag): the caller decides when;
// PX4 fuses it at about 10 Hz from averaged samples.
#include <array>
#include <span>

#include "uavkf/core/so3.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// A multirotor's accelerometer in the rotor plane reads the drag of the air moving past it:
/// thrust is along z_b, so the body x/y specific force is the momentum and body drag, linear
/// in the air-relative velocity (Mahony, Kumar & Corke 2012; PX4 EKF2's multirotor drag
/// fusion, EKF2_MCOEF):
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
      H->block<2, 3>(0, kVel.offset) = -drag_per_s * Rt.topRows<2>();
      H->block<2, 2>(0, kWind.offset) = drag_per_s * Rt.topLeftCorner<2, 2>();
      H->block<2, 3>(0, kAtt.offset) = -drag_per_s * so3::hat<double>(air_b).topRows<2>();
      H->block<2, 2>(0, kAccelBias.offset).setIdentity();
    }
    return -drag_per_s * air_b.head<2>() + x.get<kAccelBias>().head<2>();
  }
};

/// The IMU summed over one drag interval (dt_s and delta_velocity_mps are read).
struct DragSample {
  ImuSample imu;
};

struct DragParams {
  /// Momentum-drag coefficient μ of the vehicle, 1/s (EKF2_MCOEF's default 0.15; the
  /// simulator's F450-class quadrotor has 0.17 at hover). Noise: the rotor-plane specific
  /// force's noise and model error (vibration, μ varying with thrust).
  double drag_per_s = 0.15;
  double noise_sigma_mps2 = 0.3;
};

class DragAid {
 public:
  static constexpr std::array kChannels{"drag"};
  using Report = AidingReport<2>;

  DragParams params;
  std::array<AidPolicy, 2> policy = gates<2>(5.0, 20);  ///< 5σ, reopened after 20

  template <class Core>
  requires kHasMagWind<typename Core::State> Report fuse(Core& ins, const DragSample& s) {
    const ImuSample& imu = s.imu;
    if (!(imu.dt_s > 0.0) || !imu.delta_velocity_mps.allFinite()) return {};
    return ins.fuse_rows(MultirotorDrag{params.drag_per_s},
                         Vec<2>(imu.delta_velocity_mps.head<2>() / imu.dt_s),
                         Vec<2>::Constant(params.noise_sigma_mps2), std::span(policy));
  }
};

}  // namespace uavkf::nav
