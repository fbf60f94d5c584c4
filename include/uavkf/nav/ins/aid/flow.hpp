#pragma once
// Optical flow: the flow less the sensor's own gyro (the IMU's rate when the flow sensor has
// none) is the ground's line-of-sight rate, σ between the noise limits by quality.
// OutsideValidity without a ground plane (no range yet, aid/range.hpp), below min_height_m,
// at low quality or beyond max_rate_radps.
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <span>

#include "uavkf/core/so3.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// Optical flow as the ground's line-of-sight rate (rad/s) after the sensor's rotation is
/// removed, the PX4Flow model of PX4 EKF2 in its sign convention (data/flight_log.hpp):
///   h = [v_y, −v_x]_b / d,  v_b = R(q)ᵀ v_n,  d = (g − p_z) / cos(tilt) the range along z_b.
/// Jacobians: ∂v_b/∂v = Rᵀ, ∂v_b/∂δθ = [v_b]× (Rᵀ → (I − [δθ]×) Rᵀ), and 1/d = cos(tilt)/(g − p_z).
struct OpticalFlowRate {
  static constexpr int kDim = 2;
  double ground_down_m = 0.0;
  template <InsStateLayout S>
  Vec<2> operator()(const S& x, Mat<2, kDof<S>>* H = nullptr) const {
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
      H->template block<2, 3>(0, kVel.offset) = inv_d * A * R.transpose();
      H->template block<2, 3>(0, kAtt.offset) = inv_d * A * so3::hat<double>(v_b) + w * c.gradient / height;
      H->col(kPos.offset + 2) = w * (c.value / (height * height));
    }
    return inv_d * w;
  }
};

/// PX4 EKF2's defaults (EKF2_OF_N_MIN / _MAX).
struct FlowParams {
  double noise_min_radps = 0.15;  ///< at quality 1
  double noise_max_radps = 0.5;   ///< at quality 0
  double min_quality = 0.1;
  double min_height_m = 0.3;  ///< below it the ground is too close to resolve
  double max_rate_radps = 2.5;
};

class FlowAid {
 public:
  static constexpr std::array kChannels{"flow"};
  static constexpr auto kStream = &FlightLog::flow;
  using Report = AidingReport<2>;

  FlowParams params;
  std::array<AidPolicy, 2> policy = gates<2>(3.0, 20);  ///< 3σ, reopened after 20 (EKF2_OF_GATE)

  template <class Core>
  Report fuse(Core& ins, const FlowSample& f) {
    if (!ins.initialised() || !(f.dt_s > 0.0) || !f.flow_rad.allFinite() || !std::isfinite(f.quality))
      return {};
    const Vec<2> gyro = f.gyro_rad.head<2>().allFinite() ? Vec<2>(f.gyro_rad.head<2>() / f.dt_s)
                                                         : Vec<2>(ins.body_rate().template head<2>());
    const Vec<2> z = f.flow_rad / f.dt_s - gyro;
    const std::optional<double> ground = ins.ground_down_m();
    const double height = ground ? *ground - ins.belief().mean.template get<kPos>().z() : 0.0;
    if (!ground || height < params.min_height_m || f.quality < params.min_quality ||
        z.norm() > params.max_rate_radps)
      return Report::not_used(Status::OutsideValidity);
    const double q = std::min(1.0, f.quality);
    const double sigma = params.noise_max_radps - (params.noise_max_radps - params.noise_min_radps) * q;
    return ins.fuse_rows(OpticalFlowRate{*ground}, z, Vec<2>::Constant(sigma), std::span(policy));
  }

  static bool aids_horizontal_velocity(const Report& r) { return r.status == Status::Accepted; }
};

}  // namespace uavkf::nav
