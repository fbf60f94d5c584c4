#pragma once
// UWB two-way ranging to anchors at known positions: one range to one anchor per sample.
#include <algorithm>
#include <array>
#include <optional>
#include <span>

#include "uavkf/core/so3.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

/// Distance from the antenna (lever arm l_b) to an anchor at a_n: h = |p + R l_b − a|,
/// ∂h/∂p = uᵀ, ∂h/∂δθ = −uᵀ R [l_b]×, u the unit line of sight.
struct UwbRange {
  static constexpr int kDim = 1;
  Vec<3> anchor_n = Vec<3>::Zero();
  Vec<3> lever_arm_b = Vec<3>::Zero();
  template <InsStateLayout S>
  Vec<1> operator()(const S& x, Mat<1, kDof<S>>* H = nullptr) const {
    const Mat<3, 3> R = x.template get<kAtt>().toRotationMatrix();
    const Vec<3> d = x.template get<kPos>() + R * lever_arm_b - anchor_n;
    const double r = d.norm();
    if (H) {
      H->setZero();
      // At the anchor the direction is undefined: no gradient (the update then does nothing).
      if (r > 1e-9) {
        const Vec<3> u = d / r;
        H->template block<1, 3>(0, kPos.offset) = u.transpose();
        H->template block<1, 3>(0, kAtt.offset) = -u.transpose() * R * so3::hat<double>(lever_arm_b);
      }
    }
    return Vec<1>(r);
  }
};

/// A range with the position of its anchor (NED, m).
struct UwbAnchoredRange {
  UwbSample range;
  Vec<3> anchor_n;
};

struct UwbParams {
  double noise_sigma_m = 0.1;
  Vec<3> lever_arm_b = Vec<3>::Zero();
};

class UwbAid {
 public:
  static constexpr std::array kChannels{"uwb"};
  static constexpr auto kStream = &FlightLog::uwb;
  using Report = AidingReport<1>;

  UwbParams params;
  std::array<AidPolicy, 1> policy = gates<1>(5.0, 20);  ///< 5σ, reopened after 20

  /// A log's range with its anchor from the log's table; none for an unknown anchor.
  static std::optional<UwbAnchoredRange> input(const FlightLog& log, const UwbSample& s) {
    const auto a = std::find_if(log.uwb_anchors.begin(), log.uwb_anchors.end(),
                                [&](const UwbAnchor& anchor) { return anchor.id == s.anchor; });
    if (a == log.uwb_anchors.end()) return std::nullopt;
    return UwbAnchoredRange{s, a->p_n};
  }

  template <class Core>
  Report fuse(Core& ins, const UwbAnchoredRange& s) {
    if (!s.anchor_n.allFinite()) return {};
    return ins.fuse_rows(UwbRange{s.anchor_n, params.lever_arm_b}, Vec<1>(s.range.range_m),
                         Vec<1>(params.noise_sigma_m), std::span(policy));
  }
};

}  // namespace uavkf::nav
