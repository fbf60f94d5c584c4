#pragma once
// Height above ground from a downward range finder (sonar, ToF, lidar) and the accelerometer:
// the small standalone altitude Kalman filter of the UAV survey's ref. [24] (Hetényi, Gótzy &
// Blázovics, "Sensor fusion with enhanced Kalman Filter for altitude control of quadrotors",
// SACI 2016, doi:10.1109/SACI.2016.7507412), which fuses sonar height with the accelerometer
// because either alone is too noisy (sonar) or drifts (double-integrated acceleration) for
// altitude control. Built from the library's parts, not a new filter: the linear Kf
// (filters/kf.hpp) on the vertical channel below, the range reading as a LinearObservation
// (models/linear.hpp), a ChiSquareGate (filters/robust/chi_square_gate.hpp) per sensor.
//
// State x = (h, ḣ, b): height above ground (m, up), climb rate (m/s, up, = −v_d in NED) and
// the bias of the measured climb acceleration (m/s²), i.e. the accelerometer's error along
// the vertical (for a near-level vehicle its z_b bias, sign flipped; scale-factor error times
// gravity is part of it).
//
// Input (per IMU sample; NED world, FRD body as in the rest of nav/): the delta velocity dv_b
// over dt and the caller's attitude q_nb (mid-interval if it can):
//   f_n = R_nb dv_b / dt,   u = −(f_n,z + g)                                        (1)
// the measured climb acceleration: the specific force plus gravity is the acceleration
// (a_n = f_n + g e_z), and up is −z_n. Hovering, f_b = (0, 0, −g), so u = 0.
//
// Dynamics (constant acceleration over the sample, exact for a sampled IMU):
//   h' = h + ḣ dt + ½ dt² (u − b),   ḣ' = ḣ + dt (u − b),   b' = b + w_b             (2)
//   x' = F x + B u,  F = [1 dt −dt²/2; 0 1 −dt; 0 0 1],  B = (dt²/2, dt, 0)ᵀ.
// The Kf propagates F x and P' = F P Fᵀ + Q; the known input B u only shifts the mean (it is
// deterministic, so it leaves the covariance alone) and is added after the Kf's step.
// Q is the exact discretisation (Van Loan 1978) of white acceleration noise of density N
// on ḣ and a bias random walk of density K on b, ∫₀^dt Φ(s) G Qc Gᵀ Φ(s)ᵀ ds:
//   Q = N² [dt³/3 dt²/2 0; dt²/2 dt 0; 0 0 0]
//     + K² [dt⁵/20 dt⁴/8 −dt³/6; dt⁴/8 dt³/3 −dt²/2; −dt³/6 −dt²/2 dt]               (3)
//
// Range finder (flat ground, range along z_b; cos θ = (R_nb e_z)·e_z, the tilt of z_b from
// the vertical, as in sim/range_finder.hpp):
//   z = r cos θ,   H = (1, 0, 0),   R = σ_r² cos²θ + (r sin θ σ_θ)²                  (4)
// the second term the caller's tilt error σ_θ mapped into height. Readings outside
// [min_range_m, max_range_m] (a sonar's 0 m "no echo", a lidar's 300 m "nothing seen") or
// beyond max_tilt_rad are refused before the filter; the rest pass a χ² gate, which rejects
// spikes and multipath echoes. After `lockout_after` rejections in a row the gate opens (its
// lock-out recovery): a genuine step in the ground (flying over a table) is then accepted.
//
// Barometer (optional): z = h + n, the barometric height above the take-off point, so only
// valid over flat ground; this 3-state filter has no baro bias state, so σ_baro must cover
// the barometer's drift over the flight (use nav/ins/ins_filter.hpp to estimate that bias).
//
// Bad input (NaN/Inf, dt ≤ 0, a zero quaternion) returns Status::InvalidInput and leaves the
// state untouched. Fixed size throughout: no heap allocation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Geometry>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/filters/kf.hpp"
#include "uavkf/filters/robust/chi_square_gate.hpp"
#include "uavkf/models/linear.hpp"

namespace uavkf::nav {

/// Index constants of the altitude state.
enum AltitudeIdx : int { kHeight = 0, kClimbRate = 1, kClimbAccelBias = 2 };
using AltitudeState = Vec<3>;

/// The vertical channel (2)–(3) as a LinearProcessModel for Kf: the unforced part F x; the
/// input term B u is applied by RangeAltitudeKf.
struct VerticalChannel {
  using State = AltitudeState;
  double accel_noise_density = 5e-3;     ///< N, m/s²/√Hz (white noise of u)
  double accel_bias_random_walk = 2e-2;  ///< K, m/s³/√Hz

  Mat<3, 3> F(double dt) const {
    Mat<3, 3> f;
    f << 1.0, dt, -0.5 * dt * dt,  //
        0.0, 1.0, -dt,             //
        0.0, 0.0, 1.0;
    return f;
  }
  static Vec<3> B(double dt) { return Vec<3>(0.5 * dt * dt, dt, 0.0); }
  Mat<3, 3> Q(double dt) const {
    const double n2 = accel_noise_density * accel_noise_density;
    const double k2 = accel_bias_random_walk * accel_bias_random_walk;
    const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt, dt5 = dt4 * dt;
    Mat<3, 3> q;
    q << n2 * dt3 / 3.0 + k2 * dt5 / 20.0, n2 * dt2 / 2.0 + k2 * dt4 / 8.0, -k2 * dt3 / 6.0,  //
        n2 * dt2 / 2.0 + k2 * dt4 / 8.0, n2 * dt + k2 * dt3 / 3.0, -k2 * dt2 / 2.0,           //
        -k2 * dt3 / 6.0, -k2 * dt2 / 2.0, k2 * dt;
    return q;
  }
  template <class T>
  VecT<T, 3> operator()(const VecT<T, 3>& x, double dt) const {
    return F(dt).template cast<T>() * x;
  }
};

/// Units in the names. Defaults: the simulator's range finder (MaxBotix MB1240 class sonar)
/// and a MEMS accelerometer, with margin on N and K for what the model leaves out (scale
/// factor and misalignment against changing thrust, vibration).
struct RangeAltitudeParams {
  double accel_noise_density = 5e-3;  ///< m/s²/√Hz, N of (3)
  /// K of (3), m/s³/√Hz. Far above a MEMS bias walk (~4e-4) on purpose: the state is the
  /// bias along the vertical, and the horizontal accelerometer biases leak into it as
  /// b_xy sin θ whenever the vehicle tilts (40 mg turn-on bias at 10° tilt: 0.07 m/s², varying
  /// with the manoeuvre). 2e-2 lets the bias follow that; with a calibrated IMU or in hover
  /// 1e-3 is tighter (docs/altitude.md has the measured figures).
  double accel_bias_random_walk = 2e-2;
  double initial_height_sigma_m = 0.5;  ///< at reset()
  double initial_climb_rate_sigma_mps = 0.5;
  double initial_accel_bias_sigma_mps2 = 0.5;  ///< a MEMS turn-on bias (≈ 40 mg) and scale
  double range_noise_sigma_m = 0.03;           ///< σ_r of (4)
  double attitude_sigma_rad = 0.02;            ///< σ_θ of (4): the caller's tilt error (0: exact)
  double min_range_m = 0.2;                    ///< readings outside [min, max] are refused
  double max_range_m = 7.0;
  double max_tilt_rad = 0.5;        ///< beyond it the beam misses the ground below
  double baro_noise_sigma_m = 0.5;  ///< covers the baro drift too: there is no bias state
  GateOptions range_gate{.probability = 0.9999};
  GateOptions baro_gate{.probability = 0.9999};
  double gravity_mps2 = 9.80665;
};

/// Why a height measurement was not fused (None when it was).
enum class HeightRejection : std::uint8_t {
  None,
  InvalidInput,  ///< NaN/Inf reading or attitude
  OutOfRange,    ///< outside [min_range_m, max_range_m]
  TooTilted,     ///< tilt beyond max_tilt_rad
  Gate,          ///< failed the χ² gate (report.test_ratio > 1)
  Numerical,     ///< the update failed numerically
};

/// The record every height measurement leaves (STYLE.md 6).
struct HeightFusion {
  Status status =
      Status::InvalidInput;  ///< Accepted, GatedOut (gate), OutsideValidity (out of range, tilted), ...
  HeightRejection reason = HeightRejection::InvalidInput;
  double height_m = std::numeric_limits<double>::quiet_NaN();  ///< the reading as height, z of (4)
  double sigma_m = std::numeric_limits<double>::quiet_NaN();   ///< its σ, √R of (4)
  UpdateReport<1> report{
      .innovation = Vec<1>::Zero(),
      .S = Mat<1, 1>::Zero()};  ///< the Kf's record: innovation, S, NIS, test ratio (when reached)
};

class RangeAltitudeKf {
 public:
  using Belief = Gaussian<AltitudeState>;

  explicit RangeAltitudeKf(RangeAltitudeParams p = {}, double height_m = 0.0)
      : p_(p),
        kf_(VerticalChannel{.accel_noise_density = p.accel_noise_density,
                            .accel_bias_random_walk = p.accel_bias_random_walk}),
        range_gate_(p.range_gate),
        baro_gate_(p.baro_gate) {
    reset(height_m);
  }

  /// Height h (m above ground), climb rate 0 and bias 0 with the initial σ of the parameters.
  Status reset(double height_m, double climb_rate_mps = 0.0) {
    if (!std::isfinite(height_m) || !std::isfinite(climb_rate_mps)) return Status::InvalidInput;
    b_.mean = AltitudeState(height_m, climb_rate_mps, 0.0);
    b_.cov = Vec<3>(p_.initial_height_sigma_m * p_.initial_height_sigma_m,
                    p_.initial_climb_rate_sigma_mps * p_.initial_climb_rate_sigma_mps,
                    p_.initial_accel_bias_sigma_mps2 * p_.initial_accel_bias_sigma_mps2)
                 .asDiagonal();
    return Status::Accepted;
  }

  /// One IMU sample: delta velocity dv_b (m/s, body FRD) over dt_s (> 0), attitude q_nb
  /// (body → NED; normalised here). Equations (1)–(3).
  Status predict(const Vec<3>& delta_velocity_b, double dt_s, const Eigen::Quaterniond& q_nb) {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !delta_velocity_b.allFinite() || !attitude_ok(q_nb))
      return Status::InvalidInput;
    const Vec<3> f_n = q_nb.normalized() * Vec<3>(delta_velocity_b / dt_s);
    const double u = -(f_n.z() + p_.gravity_mps2);  // (1)
    Belief next = b_;
    const Status s = kf_.predict(next, dt_s);  // F x, F P Fᵀ + Q
    if (s != Status::Accepted) return s;
    next.mean += VerticalChannel::B(dt_s) * u;  // + B u of (2)
    if (!next.mean.allFinite()) return Status::NumericalFailure;
    b_ = next;
    return Status::Accepted;
  }
  Status predict(const ImuSample& imu, const Eigen::Quaterniond& q_nb) {
    return predict(imu.delta_velocity_mps, imu.dt_s, q_nb);
  }

  /// One range reading r (m along z_b) at attitude q_nb: equation (4), range and tilt
  /// checks, then the χ² gate.
  HeightFusion fuse_range(double range_m, const Eigen::Quaterniond& q_nb) {
    HeightFusion out;
    if (!std::isfinite(range_m) || !attitude_ok(q_nb)) return out;
    const double cos_tilt = (q_nb.normalized() * Vec<3>::UnitZ()).z();
    out.status = Status::OutsideValidity;
    if (range_m < p_.min_range_m || range_m > p_.max_range_m) {
      out.reason = HeightRejection::OutOfRange;
      return out;
    }
    if (cos_tilt < std::cos(p_.max_tilt_rad)) {
      out.reason = HeightRejection::TooTilted;
      return out;
    }
    const double sin_tilt = std::sqrt(std::max(0.0, 1.0 - cos_tilt * cos_tilt));
    const double var = p_.range_noise_sigma_m * p_.range_noise_sigma_m * cos_tilt * cos_tilt +
                       std::pow(range_m * sin_tilt * p_.attitude_sigma_rad, 2);
    return fuse_height(range_m * cos_tilt, var, range_gate_, out);
  }
  HeightFusion fuse_range(const RangeSample& r, const Eigen::Quaterniond& q_nb) {
    return fuse_range(r.range_m, q_nb);
  }

  /// Barometric height above the take-off ground (m): the caller's baro altitude minus its
  /// reading on the ground. σ = baro_noise_sigma_m.
  HeightFusion fuse_baro(double height_m) {
    HeightFusion out;
    if (!std::isfinite(height_m)) return out;
    return fuse_height(height_m, p_.baro_noise_sigma_m * p_.baro_noise_sigma_m, baro_gate_, out);
  }

  const Belief& belief() const { return b_; }
  /// Sets the whole state (checkpoint, tests); refused unless finite and symmetric PSD.
  Status set_belief(const Belief& b) {
    if (!belief_is_valid(b) || !is_symmetric_psd(b.cov)) return Status::InvalidInput;
    b_ = b;
    return Status::Accepted;
  }
  double height_m() const { return b_.mean(kHeight); }
  double climb_rate_mps() const { return b_.mean(kClimbRate); }
  double accel_bias_mps2() const { return b_.mean(kClimbAccelBias); }
  const RangeAltitudeParams& params() const { return p_; }
  const ChiSquareGate& range_gate() const { return range_gate_; }

 private:
  static bool attitude_ok(const Eigen::Quaterniond& q) { return q.coeffs().allFinite() && q.norm() > 1e-6; }

  HeightFusion fuse_height(double z, double var, ChiSquareGate& gate, HeightFusion& out) {
    static const LinearObservation<1, 3> kHeightObservation{Mat<1, 3>(1.0, 0.0, 0.0)};  // H of (4)
    out.height_m = z;
    out.sigma_m = std::sqrt(var);
    out.report = kf_.update(b_, kHeightObservation, Vec<1>(z), Mat<1, 1>(var), gate);
    out.status = out.report.status;
    // An if-chain, not a switch: any other status (e.g. a newer Status value) is InvalidInput.
    if (out.status == Status::Accepted) {
      out.reason = HeightRejection::None;
    } else if (out.status == Status::GatedOut) {
      out.reason = HeightRejection::Gate;
    } else if (out.status == Status::NumericalFailure) {
      out.reason = HeightRejection::Numerical;
    } else {
      out.reason = HeightRejection::InvalidInput;
    }
    return out;
  }

  RangeAltitudeParams p_;
  Kf<VerticalChannel> kf_;
  ChiSquareGate range_gate_, baro_gate_;
  Belief b_{AltitudeState::Zero(), Mat<3, 3>::Identity()};
};

}  // namespace uavkf::nav
