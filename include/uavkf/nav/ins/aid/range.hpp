#pragma once
// Range finder along z_b to a flat ground (the simulator's flat terrain; no terrain state).
// Control: the first usable reading after an initialisation or InsCore::reset_ground()
// places the ground plane under the current estimate (down = p_z + r cos tilt; Accepted with
// innovation_sigma 0: nothing fused), the later ones observe the height above it.
// OutsideValidity beyond the range limits or the tilt limit. Conventions: NED navigation
// frame, FRD body, q_nb with the body-frame error q = q̂ ⊗ Exp(δθ), R(q) ≈ R(q̂)(I + [δθ]×).
#include <array>
#include <cmath>
#include <span>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// Range along the body z axis to the ground plane: h = (g − p_z) / cos(tilt).
struct RangeToGround {
  static constexpr int kDim = 1;
  double ground_down_m = 0.0;
  template <InsStateLayout S>
  Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    const TiltCosine c(x.template get<kAtt>().toRotationMatrix());
    const double height = ground_down_m - x.template get<kPos>().z();
    if (H) {
      H->setZero();
      (*H)(0, kPos.offset + 2) = -1.0 / c.value;
      H->template block<1, 3>(0, kAtt.offset) = -height / (c.value * c.value) * c.gradient;
    }
    return Vec<1>(height / c.value);
  }
};

/// PX4 EKF2's defaults (EKF2_RNG_NOISE, EKF2_RNG_SFE).
struct RangeParams {
  double noise_sigma_m = 0.1;
  double noise_per_m = 0.05;  ///< σ² = noise² + (per_m · r)²
  double min_m = 0.1, max_m = 30.0;
  double max_tilt_rad = 0.7;
};

class RangeAid {
 public:
  static constexpr std::array kChannels{"range"};
  static constexpr auto kStream = &FlightLog::range;
  using Report = AidingReport<1>;

  RangeParams params;
  std::array<AidPolicy, 1> policy = gates<1>(5.0, 20);  ///< 5σ, reopened after 20 (EKF2_RNG_GATE)

  template <class Core>
  Report fuse(Core& ins, const RangeSample& s) {
    if (!ins.initialised() || !std::isfinite(s.range_m)) return {};
    const double c = TiltCosine(ins.belief().mean.template get<kAtt>().toRotationMatrix()).value;
    if (!(s.range_m >= params.min_m && s.range_m <= params.max_m) || c < std::cos(params.max_tilt_rad))
      return Report::not_used(Status::OutsideValidity);
    if (!ins.ground_down_m()) {
      ins.place_ground(ins.belief().mean.template get<kPos>().z() + s.range_m * c);
      return Report::not_used(Status::Accepted);
    }
    return ins.fuse_rows(RangeToGround{*ins.ground_down_m()}, Vec<1>(s.range_m),
                         Vec<1>(std::hypot(params.noise_sigma_m, params.noise_per_m * s.range_m)),
                         std::span(policy));
  }
};

}  // namespace uavkf::nav
