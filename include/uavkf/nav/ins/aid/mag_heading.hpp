#pragma once
// Heading from the magnetometer: the Schmidt heading-only update of the AHRS
// (nav/heading_update.hpp: update_heading, through the one correction), gated like the other
// sensors. No disturbance logic here: see KalmanAhrs for it. OutsideValidity for a vertical
// field (no heading). With the field states the body-field estimate is taken off the reading
// as if exact (its uncertainty is not in S): fuse the field itself (aid/mag_field.hpp) there.
#include <array>
#include <cmath>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/attitude_models.hpp"
#include "uavkf/nav/heading_update.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

struct MagHeadingParams {
  double sigma_rad = 0.05;
};

class MagHeadingAid {
 public:
  static constexpr std::array kChannels{"mag"};
  static constexpr auto kStream = &FlightLog::mag;
  using Report = AidingReport<1>;

  MagHeadingParams params;
  /// 3σ, never reopened (EKF2_HDG_GATE): a disturbance can last, and the heading variance,
  /// growing while heading is held, widens the gate by itself.
  std::array<AidPolicy, 1> policy = gates<1>(3.0, 0);

  // The row's policy decides on the innovation of the heading-only row (a gate rejects, a
  // robust policy inflates R_eff) and the Schmidt update fuses it with the R_eff it chose.
  template <class Core>
  Report fuse(Core& ins, const MagSample& m) {
    Report r;
    if (!ins.initialised() || !m.field_b_gauss.allFinite()) return r;
    auto& b = ins.mutable_belief();
    Vec<3> field_b = m.field_b_gauss;
    if constexpr (kHasMagWind<typename Core::State>) field_b -= b.mean.template get<kBodyField>();
    const HeadingObservation o =
        observe_heading(b.mean.template get<kAtt>(), field_b, ins.params().declination_rad);
    if (!std::isfinite(o.innovation)) return Report::not_used(Status::OutsideValidity);
    const double var = params.sigma_rad * params.sigma_rad;
    const Mat<1, 1> pzz{(o.J * b.cov.template block<3, 3>(kAtt.offset, kAtt.offset) * o.J.transpose())(0, 0)};
    const Mat<1, 1> R{var};
    Mat<1, 1> r_eff = R;
    const Vec<1> nu{o.innovation};
    const double S = pzz(0, 0) + var;
    const Decision d = policy[0](Innovation<1>{nu, pzz, R, nu(0) * nu(0) / S, 0}, r_eff);
    r.innovation(0) = nu(0);
    r.innovation_sigma(0) = std::sqrt(S);
    r.test_ratio(0) = d.test_ratio;
    if (!d.accept)
      r.status = Status::GatedOut;
    else
      r.status =
          update_heading<kAtt, kGyroBias>(b, o, r_eff(0, 0)) ? Status::Accepted : Status::NumericalFailure;
    r.row_status[0] = r.status;
    return r;
  }
};

}  // namespace uavkf::nav
