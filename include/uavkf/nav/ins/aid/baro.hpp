#pragma once
// Barometric height above the origin, with the barometer's slowly varying bias in the state
// (its random walk is the core's baro_bias_random_walk).
#include <array>
#include <span>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// h = −p_z + b_baro.
struct BaroHeight {
  static constexpr int kDim = 1;
  template <InsStateLayout S>
  Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    if (H) {
      H->setZero();
      (*H)(0, kPos.offset + 2) = -1.0;
      (*H)(0, kBaroBias.offset) = 1.0;
    }
    return Vec<1>(-x.template get<kPos>().z() + x.template get<kBaroBias>()(0));
  }
};

struct BaroParams {
  double noise_sigma_m = 0.5;
};

class BaroAid {
 public:
  static constexpr std::array kChannels{"baro"};
  static constexpr auto kStream = &FlightLog::baro;
  using Report = AidingReport<1>;

  BaroParams params;
  std::array<AidPolicy, 1> policy = gates<1>(5.0, 100);  ///< 5σ, reopened after 100 (EKF2_BARO_GATE)

  template <class Core>
  Report fuse(Core& ins, const BaroSample& s) {
    return ins.fuse_rows(BaroHeight{}, Vec<1>(s.altitude_m), Vec<1>(params.noise_sigma_m), std::span(policy));
  }
};

}  // namespace uavkf::nav
