#pragma once
// Zero velocity at rest (ZUPT): the caller knows the vehicle is at rest (e.g.
// nav/rest_detector.hpp and a range finder on the ground) and says so with a ZeroVelocityTag.
// Ungated by default: the rest decision is the caller's.
#include <array>
#include <span>

#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// h = v_n.
struct ZeroVelocity {
  static constexpr int kDim = 3;
  template <InsStateLayout S>
  Vec<3> operator()(const S& x, Mat<3, kDof<S>>* H = nullptr) const {
    if (H) {
      H->setZero();
      H->template block<3, 3>(0, kVel.offset).setIdentity();
    }
    return x.template get<kVel>();
  }
};

/// The vehicle is at rest now.
struct ZeroVelocityTag {};

struct ZeroVelocityParams {
  double sigma_mps = 0.03;
};

class ZeroVelocityAid {
 public:
  static constexpr std::array kChannels{"zero velocity"};
  using Report = AidingReport<3>;

  ZeroVelocityParams params;
  std::array<AidPolicy, 3> policy = {Standard{}, Standard{}, Standard{}};

  template <class Core>
  Report fuse(Core& ins, ZeroVelocityTag) {
    return ins.fuse_rows(ZeroVelocity{}, Vec<3>::Zero(), Vec<3>::Constant(params.sigma_mps),
                         std::span(policy));
  }
};

}  // namespace uavkf::nav
