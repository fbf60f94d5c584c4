#pragma once
// Madgwick's gradient-descent attitude filter, 6D (gyro + accel) and 9D (+ mag).
//
// References:
//   S. O. H. Madgwick, "An efficient orientation filter for inertial and inertial/magnetic
//   sensor arrays", report, University of Bristol, 2010: §3.1 rate q̇_ω = ½ q ⊗ ω,
//   §3.2 one normalised gradient step on f(q, d, s) = R(q)ᵀ d − s with ∇f = Jᵀ f, §3.3 fusion
//   q̇ = q̇_ω − β ∇f / |∇f|, §3.4 magnetic reference b = [√(h_x² + h_y²), 0, h_z], §3.6 β.
//   Madgwick, MadgwickAHRS.c (x-io Technologies, 2011-2012), the reference C implementation.
//
// Frame. The report's Earth frame has z up and the magnetic reference along x: NWU. The filter
// keeps q_nb (NED) and evaluates each step in NWU, because it is not invariant under a change
// of Earth frame: the unit-form R(q) of the report adds (1 − |q|²) d to R(q)ᵀ d, so the
// gradient's radial part, which the step normalisation includes, depends on d. A NED rewrite
// is a different filter (BROAD trial 02, β = 0.12, C reference: 3.19° total RMSE, not 1.50°).
// The gyro-bias compensation of §3.5 (ζ) is not included, as in MadgwickAHRS.c.
//
// Magnetic reference. MadgwickAHRS.c computes |h_xy| into a variable named _2bx and then uses
// it where the report has 2 b_x (likewise _2bz), so its magnetic objective is R(q)ᵀ (b/2) − m:
// a reference of half the unit length. The minimiser is unchanged, but the magnetometer's
// share of the gradient is smaller, so the estimates differ. Paper is the filter as published;
// HalvedAsOriginalC is the C code, the one whose numbers the BROAD authors published
// (Laidig et al. 2021) and the one that reproduces them.
#include <cstdint>
#include <stdexcept>

#include "uavkf/nav/attitude_update.hpp"

namespace uavkf::nav {

enum class MadgwickMagReference : std::uint8_t {
  Paper,              ///< d_b = b (report §3.4)
  HalvedAsOriginalC,  ///< d_b = b / 2 (MadgwickAHRS.c)
};

struct MadgwickParams {
  /// β, rad/s: the rate of the gradient correction; the report sets β = √(3/4) ω̃_β for a gyro
  /// error of ω̃_β rad/s (§3.6). Larger trusts the accel/mag more. Default: MadgwickAHRS.c's.
  double beta = 0.1;
  MadgwickMagReference mag_reference = MadgwickMagReference::Paper;
};

struct MadgwickState {
  Eigen::Quaterniond q_nb = Eigen::Quaterniond::Identity();  ///< body → NED
};

namespace detail {

/// Jᵀ f for f(q) = R(q)ᵀ d − s (report §3.2), in Eigen's order (x, y, z, w). R(q) is the unit-form
/// polynomial I + 2w[v]× + 2[v]×² (diagonal 1 − 2(q_j² + q_k²)) of the report and the C code;
/// its derivative off the unit sphere differs from other forms, and the step is normalised
/// with the radial part included, so the form matters for reproducing them.
inline Eigen::Vector4d madgwick_gradient(const Eigen::Quaterniond& q, const Vec<3>& d, const Vec<3>& s) {
  const double w = q.w();
  const Vec<3> v = q.vec();
  const Vec<3> f = q.conjugate() * d - s;
  Eigen::Vector4d g;
  g.head<3>() = 2.0 * (w * f.cross(d) + v.dot(d) * f + v.dot(f) * d - 2.0 * d.dot(f) * v);
  g(3) = 2.0 * d.cross(v).dot(f);
  return g;
}

}  // namespace detail

class Madgwick {
 public:
  explicit Madgwick(const MadgwickParams& params = {}, const MadgwickState& state = {}) : params_(params) {
    set_state(state);
  }

  /// 9D update: gyro (rad/s), accel (specific force, any unit), mag (any unit), over dt_s ≥ 0
  /// (any spacing). A zero or non-finite mag falls back to 6D, a zero or non-finite accel to
  /// the gyro alone; the mag is never used without the accel (its reference needs the tilt).
  AttitudeUpdate update(const Vec<3>& gyro_radps, const Vec<3>& accel, const Vec<3>& mag_b, double dt_s) {
    return step(gyro_radps, accel, &mag_b, dt_s);
  }

  /// 6D update: gyro and accel only.
  AttitudeUpdate update(const Vec<3>& gyro_radps, const Vec<3>& accel, double dt_s) {
    return step(gyro_radps, accel, nullptr, dt_s);
  }

  const Eigen::Quaterniond& q_nb() const { return state_.q_nb; }
  const MadgwickState& state() const { return state_; }
  const MadgwickParams& params() const { return params_; }

  /// Normalises q_nb; throws std::invalid_argument for a zero or non-finite one.
  void set_state(const MadgwickState& s) {
    const double n = s.q_nb.norm();
    if (!std::isfinite(n) || n == 0.0)
      throw std::invalid_argument("Madgwick: q_nb must be finite and non-zero");
    state_.q_nb = s.q_nb.normalized();
  }

 private:
  AttitudeUpdate step(const Vec<3>& gyro, const Vec<3>& accel, const Vec<3>* mag, double dt) {
    AttitudeUpdate r;
    if (!gyro.allFinite() || !std::isfinite(dt) || dt < 0.0) return r;
    // NED -> NWU is a half turn about x; multiplying by it permutes and negates (exact).
    const Eigen::Quaterniond nwu_from_ned(0.0, 1.0, 0.0, 0.0);
    const Eigen::Quaterniond q = nwu_from_ned * state_.q_nb;
    Eigen::Vector4d q_dot = detail::quaternion_rate(q, gyro);
    Vec<3> a, m;
    r.accel_used = detail::direction(accel, a);
    if (r.accel_used) {
      Eigen::Vector4d grad = detail::madgwick_gradient(q, Vec<3>::UnitZ(), a);  // up
      r.mag_used = mag != nullptr && detail::direction(*mag, m);
      if (r.mag_used) {
        const double scale = params_.mag_reference == MadgwickMagReference::Paper ? 1.0 : 0.5;
        grad += detail::madgwick_gradient(q, scale * detail::magnetic_reference(q, m), m);
      }
      // At the exact minimum the direction is undefined: no correction (not 0/0).
      const double n = grad.norm();
      if (n > 0.0) q_dot -= params_.beta / n * grad;
    }
    Eigen::Quaterniond next = q;
    if (!detail::integrate(next, q_dot, dt)) return {Status::NumericalFailure, false, false};
    state_.q_nb = nwu_from_ned.conjugate() * next;
    r.status = Status::Accepted;
    return r;
  }

  MadgwickParams params_;
  MadgwickState state_;
};

}  // namespace uavkf::nav
