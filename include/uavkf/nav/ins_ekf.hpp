#pragma once
// Error-state INS: position, velocity, attitude, gyro and accelerometer biases and a
// barometer bias (nav/ins_models.hpp), propagated by the IMU's delta angles and velocities,
// corrected by GNSS position and velocity (lever arm), barometric height, magnetometer
// heading (the Schmidt heading-only update of the AHRS), range finder, optical flow, UWB
// ranges and zero velocity at rest (nav/ins_aiding_models.hpp). The filter is a strategy:
// InsEkf (error-state EKF, analytic Jacobians) and InsUkf (UKF on the same manifold models).
// The state layout is the mechanisation's: InsMagWindEkf / InsMagWindUkf add the Earth and
// body magnetic fields and the wind (PX4 EKF2's 24 states), with three-axis magnetometer
// fusion (fuse_mag_field) and multirotor drag fusion for the wind (fuse_drag).
//
// Every aiding sample is fused as sequential scalars (PX4 EKF2's per-axis fusion), linearised
// once, each row conditioned on those before it and gated on its own (one gate per axis,
// in σ as EKF2's *_GATE parameters) with the gate's lock-out recovery after a number of
// rejections of that axis in a row, so a receiver that comes back after an outage is accepted
// again; a sample is fused whole or not at all, and every row's innovation, predicted σ and
// test ratio come back in an AidingReport.
//
// Samples are fused in the order they are given, at the current state: offline by validity
// time, or at the delayed horizon of nav/fusion_horizon.hpp in real time.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <span>

#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/robust/chi_square_gate.hpp"
#include "uavkf/filters/ukf.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/nav/attitude_models.hpp"
#include "uavkf/nav/ins_aiding_models.hpp"
#include "uavkf/nav/ins_models.hpp"

namespace uavkf::nav {

/// Units in the names. The IMU defaults are the simulator's MEMS IMU (sim::mems_imu) with
/// margin for its scale-factor and misalignment errors, which the filter does not model;
/// the aiding defaults are PX4 EKF2's (EKF2_RNG_NOISE, EKF2_OF_N_MIN/MAX, the *_GATE values).
struct InsParams {
  double gyro_noise_density = 3e-4;        ///< rad/s/√Hz
  double accel_noise_density = 5e-3;       ///< m/s²/√Hz
  double gyro_bias_random_walk = 3e-5;     ///< rad/s²/√Hz
  double accel_bias_random_walk = 4e-4;    ///< m/s³/√Hz
  double initial_tilt_sigma_rad = 0.05;
  double initial_heading_sigma_rad = 0.2;
  double initial_velocity_sigma_mps = 0.5;
  double initial_gyro_bias_sigma_radps = 0.02;
  double initial_accel_bias_sigma_mps2 = 0.5;
  double baro_noise_sigma_m = 0.5;
  double baro_bias_random_walk = 0.02;     ///< m/√s
  double initial_baro_bias_sigma_m = 2.0;
  double heading_sigma_rad = 0.05;
  double declination_rad = 0.0;
  // InsMagWindState only. Field noise, gate and random walks are PX4 EKF2's (EKF2_MAG_NOISE,
  // EKF2_MAG_GATE, EKF2_MAG_E_NOISE / _B_NOISE as densities at its 100 Hz filter rate).
  double mag_field_noise_gauss = 0.05;
  double mag_field_gate_sigma = 3.0;
  double earth_field_random_walk = 1e-4;   ///< gauss/√s
  double body_field_random_walk = 1e-5;    ///< gauss/√s
  /// The placed field's direction: the declination's uncertainty (the World Magnetic Model's
  /// is about 0.5°); the field states then hold the heading reference as PX4's declination
  /// fusion does — a field direction as loose as its strength (6° on the 0.2-gauss
  /// horizontal field) gave the simulator's circle 1° of heading error.
  double declination_sigma_rad = 0.01;
  double initial_body_field_sigma_gauss = 0.1;    ///< hard iron left after calibration
  /// Momentum-drag coefficient μ of the vehicle, 1/s (EKF2_MCOEF's default 0.15; the
  /// simulator's F450-class quadrotor has 0.17 at hover). Drag σ: the rotor-plane
  /// specific force's noise and model error (vibration, μ varying with thrust).
  double drag_per_s = 0.15;
  double drag_noise_sigma_mps2 = 0.3;
  double drag_gate_sigma = 5.0;
  double wind_random_walk = 0.1;           ///< m/s/√s (EKF2_WIND_NSD is 0.05; light turbulence at low height needs more)
  double initial_wind_sigma_mps = 5.0;
  Vec<3> gnss_lever_arm_b = Vec<3>::Zero();
  bool gnss_height = true;                 ///< false: the barometer alone is the height reference (PX4's default)
  double gnss_accuracy_scale = 1.0;        ///< R = (scale · reported accuracy)², the starting scale if adaptive
  /// Learn the scale from the innovations (AccuracyScale): receivers often report
  /// accuracies several times their real error, which makes the filter overly cautious.
  bool gnss_accuracy_adaptive = false;
  /// Averaging length in scalar rows: 200 = 100 fixes of 2 rows, 20 s at 5 Hz — long against
  /// the tens of seconds over which GNSS position errors are correlated would be better still,
  /// but the mean must settle within a flight. Chosen on the PX4 replay flight (in-sample):
  /// its GNSS position innovation RMS is 5.43 / 2.74 / 2.38 / 2.47 / 2.68 m for 50 / 100 /
  /// 200 / 300 / 500 rows.
  double gnss_accuracy_adaptive_rows = 200.0;
  double gnss_accuracy_scale_min = 0.1;
  double range_noise_sigma_m = 0.1;
  double range_noise_per_m = 0.05;         ///< σ² = noise² + (per_m · r)² (EKF2_RNG_NOISE, _SFE)
  double range_min_m = 0.1, range_max_m = 30.0;
  double range_max_tilt_rad = 0.7;
  double flow_noise_min_radps = 0.15;      ///< at quality 1
  double flow_noise_max_radps = 0.5;       ///< at quality 0
  double flow_min_quality = 0.1;
  double flow_min_height_m = 0.3;          ///< below it the ground is too close to resolve
  double flow_max_rate_radps = 2.5;
  double uwb_noise_sigma_m = 0.1;
  Vec<3> uwb_lever_arm_b = Vec<3>::Zero();
  double zero_velocity_sigma_mps = 0.03;
  // Gates in σ of each scalar innovation.
  double gnss_position_gate_sigma = 5.0, gnss_velocity_gate_sigma = 5.0, baro_gate_sigma = 5.0,
         heading_gate_sigma = 3.0, range_gate_sigma = 5.0, flow_gate_sigma = 3.0, uwb_gate_sigma = 5.0;
  // Rejections of one axis in a row that reopen its gate (0: never). GNSS: 10 fixes; the
  // magnetometer never — a disturbance can last, and the heading variance, growing while
  // heading is held, widens the gate by itself.
  int gnss_lockout_after = 10, baro_lockout_after = 100, heading_lockout_after = 0, range_lockout_after = 20,
      flow_lockout_after = 20, uwb_lockout_after = 20, drag_lockout_after = 20;
  double gravity_mps2 = 9.80665;
};

/// One aiding sample's fusion, row by row (sequential scalars): the status of each row, its
/// innovation ν in the sensor's unit, its predicted σ = √S and its test ratio ν²/(gate² S).
/// status: Accepted when a row was fused, GatedOut when all were rejected, InvalidInput /
/// OutsideValidity when the sample was not used (belief unchanged).
template <int M> struct AidingReport {
  Status status = Status::InvalidInput;
  std::array<Status, M> row_status = filled(Status::InvalidInput);
  Vec<M> innovation = Vec<M>::Zero();
  Vec<M> innovation_sigma = Vec<M>::Zero();
  Vec<M> test_ratio = Vec<M>::Constant(std::numeric_limits<double>::quiet_NaN());

 private:
  static std::array<Status, M> filled(Status s) {
    std::array<Status, M> a;
    a.fill(s);
    return a;
  }
};

/// Covariance matching of one scale s on a receiver's reported accuracy σ (the innovation
/// form of Mehra 1970: E[ν²] = Pzz + s²σ²): s² is the running mean of (ν² − Pzz)/σ² over
/// about `rows` scalar innovations, clamped to [s_min², 1] — the reported accuracy is taken
/// as an upper bound, so a wrong P can make the filter no more confident than s_min allows.
class AccuracyScale {
 public:
  AccuracyScale(double initial, double rows, double min) : mean_(initial * initial), rows_(rows), min_(min) {}
  // The samples are averaged as they come (a clamp on each would bias the mean of these
  // skewed χ²-like samples); the clamp is on the mean.
  void learn(double nu, double pzz, double sigma_reported) {
    if (!std::isfinite(nu) || !(sigma_reported > 0.0) || !std::isfinite(pzz)) return;
    mean_ += ((nu * nu - pzz) / (sigma_reported * sigma_reported) - mean_) / rows_;
  }
  double value() const { return std::sqrt(std::clamp(mean_, min_ * min_, 1.0)); }

 private:
  double mean_, rows_, min_;
};

template <class Filter> class InsFilter {
 public:
  using State = typename Filter::State;
  static_assert(InsStateLayout<State>, "an INS filter runs on BasicInsMechanisation");
  static constexpr int N = kDof<State>;
  using Belief = Gaussian<State>;

  explicit InsFilter(InsParams p = {})
      : p_(p),
        filter_(BasicInsMechanisation<State>{.gravity_mps2 = p.gravity_mps2,
                                             .gyro_noise_density = p.gyro_noise_density,
                                             .accel_noise_density = p.accel_noise_density,
                                             .gyro_bias_random_walk = p.gyro_bias_random_walk,
                                             .accel_bias_random_walk = p.accel_bias_random_walk,
                                             .baro_bias_random_walk = p.baro_bias_random_walk,
                                             .earth_field_random_walk = p.earth_field_random_walk,
                                             .body_field_random_walk = p.body_field_random_walk,
                                             .wind_random_walk = p.wind_random_walk}),
        gnss_pos_gates_(gates<3>(p.gnss_position_gate_sigma, p.gnss_lockout_after)),
        gnss_vel_gates_(gates<3>(p.gnss_velocity_gate_sigma, p.gnss_lockout_after)),
        baro_gate_(gates<1>(p.baro_gate_sigma, p.baro_lockout_after)),
        heading_gate_(gates<1>(p.heading_gate_sigma, p.heading_lockout_after)),
        range_gate_(gates<1>(p.range_gate_sigma, p.range_lockout_after)),
        flow_gates_(gates<2>(p.flow_gate_sigma, p.flow_lockout_after)),
        uwb_gate_(gates<1>(p.uwb_gate_sigma, p.uwb_lockout_after)),
        mag_field_gates_(gates<3>(p.mag_field_gate_sigma, 0)),
        drag_gates_(gates<2>(p.drag_gate_sigma, p.drag_lockout_after)),
        gnss_position_scale_(p.gnss_accuracy_scale, p.gnss_accuracy_adaptive_rows, p.gnss_accuracy_scale_min),
        gnss_velocity_scale_(p.gnss_accuracy_scale, p.gnss_accuracy_adaptive_rows, p.gnss_accuracy_scale_min) {}

  /// Levelling on one (still) IMU sample and heading on a magnetometer sample (TRIAD),
  /// position p_n with σ position_sigma_m (a first fix, or the origin with a large σ), and
  /// the barometer's bias b = reading + p_z (non-zero for a barometer zeroed elsewhere).
  /// With the magnetic-field states the reading also places the Earth's field.
  Status initialise(const ImuSample& imu, const Vec<3>* mag_b, const Vec<3>& p_n, double position_sigma_m,
                    double baro_bias_m = 0.0) {
    if (!(imu.dt_s > 0.0)) return Status::InvalidInput;
    const std::optional<Eigen::Quaterniond> q =
        attitude_from_accel_mag(Vec<3>(imu.delta_velocity_mps / imu.dt_s), mag_b, p_.declination_rad);
    if (!q) return Status::InvalidInput;
    const double heading = mag_b ? p_.initial_heading_sigma_rad : std::numbers::pi;
    const Status s = initialise(*q, heading, p_n, position_sigma_m, baro_bias_m, imu.delta_angle_rad / imu.dt_s);
    if constexpr (kHasMagWind<State>)
      if (s == Status::Accepted && mag_b) place_earth_field(*mag_b);
    return s;
  }

  /// Initialisation at a given attitude with its heading σ (in-flight alignment: a heading
  /// from elsewhere, or none with σ = π), tilt σ from the parameters.
  Status initialise(const Eigen::Quaterniond& q_nb, double heading_sigma_rad, const Vec<3>& p_n,
                    double position_sigma_m, double baro_bias_m = 0.0, const Vec<3>& omega_b = Vec<3>::Zero()) {
    if (!q_nb.coeffs().allFinite() || !p_n.allFinite() || !(position_sigma_m > 0.0) ||
        !(heading_sigma_rad > 0.0) || !std::isfinite(baro_bias_m) || !omega_b.allFinite())
      return Status::InvalidInput;
    b_.mean = zero_state();
    b_.mean.template get<kPos>() = p_n;
    b_.mean.template get<kAtt>() = q_nb.normalized();
    b_.mean.template get<kBaroBias>() = Vec<1>(baro_bias_m);
    b_.cov.setZero();
    b_.cov.template block<3, 3>(kPosIdx, kPosIdx).diagonal().setConstant(position_sigma_m * position_sigma_m);
    b_.cov.template block<3, 3>(kVelIdx, kVelIdx).diagonal().setConstant(p_.initial_velocity_sigma_mps * p_.initial_velocity_sigma_mps);
    const double tilt = p_.initial_tilt_sigma_rad * p_.initial_tilt_sigma_rad;
    const Vec<3> down_b = q_nb.conjugate() * Vec<3>::UnitZ();
    b_.cov.template block<3, 3>(kAttIdx, kAttIdx) =
        tilt * Mat<3, 3>::Identity() + (heading_sigma_rad * heading_sigma_rad - tilt) * down_b * down_b.transpose();
    b_.cov.template block<3, 3>(kBgIdx, kBgIdx).diagonal().setConstant(p_.initial_gyro_bias_sigma_radps * p_.initial_gyro_bias_sigma_radps);
    b_.cov.template block<3, 3>(kBaIdx, kBaIdx).diagonal().setConstant(p_.initial_accel_bias_sigma_mps2 * p_.initial_accel_bias_sigma_mps2);
    b_.cov(kBbIdx, kBbIdx) = p_.initial_baro_bias_sigma_m * p_.initial_baro_bias_sigma_m;
    if constexpr (kHasMagWind<State>) {
      // The Earth's field is unknown until a reading places it (place_earth_field).
      b_.cov.template block<3, 3>(kEarthFieldIdx, kEarthFieldIdx).diagonal().setConstant(1.0);
      b_.cov.template block<3, 3>(kBodyFieldIdx, kBodyFieldIdx).diagonal().setConstant(
          p_.initial_body_field_sigma_gauss * p_.initial_body_field_sigma_gauss);
      b_.cov.template block<2, 2>(kWindIdx, kWindIdx).diagonal().setConstant(p_.initial_wind_sigma_mps *
                                                                             p_.initial_wind_sigma_mps);
      earth_field_placed_ = false;
    }
    omega_b_ = omega_b;
    ground_down_m_.reset();
    initialised_ = true;
    return Status::Accepted;
  }

  /// One IMU sample: the strapdown prediction over its dt.
  Status predict(const ImuSample& imu) {
    if (!initialised_) return Status::InvalidInput;
    if (!(imu.dt_s > 0.0) || !imu.delta_angle_rad.allFinite() || !imu.delta_velocity_mps.allFinite())
      return Status::InvalidInput;
    filter_.model.delta_angle = imu.delta_angle_rad;
    filter_.model.delta_velocity = imu.delta_velocity_mps;
    const Status s = filter_.predict(b_, imu.dt_s);
    if (s == Status::Accepted) omega_b_ = imu.delta_angle_rad / imu.dt_s - b_.mean.template get<kGyroBias>();
    return s;
  }

  struct GnssReport {
    AidingReport<3> position;  ///< 2 rows (north, east) without GNSS height
    AidingReport<3> velocity;
  };

  /// GNSS position and velocity, σ from the receiver's accuracy fields.
  GnssReport fuse_gnss(const GnssSample& g) {
    GnssReport r;
    const double h = gnss_position_scale_.value() * g.horizontal_accuracy_m;
    const double v = gnss_position_scale_.value() * g.vertical_accuracy_m;
    const double s = gnss_velocity_scale_.value() * g.speed_accuracy_mps;
    const GnssPosition position{p_.gnss_lever_arm_b};
    // Without GNSS height only the first two rows (north, east) are fused; the third is
    // reported OutsideValidity.
    if (p_.gnss_height)
      r.position = fuse_rows(position, g.p_n, Vec<3>(h, h, v), std::span(gnss_pos_gates_));
    else
      r.position = fuse_rows<3>(LeadingRows<GnssPosition, 2>{position}, Vec<2>(g.p_n.head<2>()), Vec<2>(h, h),
                                std::span(gnss_pos_gates_).template first<2>());
    r.velocity = fuse_rows(GnssVelocity{p_.gnss_lever_arm_b, omega_b_}, g.v_n, Vec<3>::Constant(s),
                           std::span(gnss_vel_gates_));
    if (p_.gnss_accuracy_adaptive) {
      const Vec<3> position_sigma(g.horizontal_accuracy_m, g.horizontal_accuracy_m, g.vertical_accuracy_m);
      learn_scale(gnss_position_scale_, r.position, position_sigma);
      learn_scale(gnss_velocity_scale_, r.velocity, Vec<3>::Constant(g.speed_accuracy_mps));
    }
    return r;
  }

  AidingReport<1> fuse_baro(const BaroSample& s) {
    return fuse_rows(BaroHeight{}, Vec<1>(s.altitude_m), Vec<1>(p_.baro_noise_sigma_m), std::span(baro_gate_));
  }

  /// Heading from the magnetometer (no disturbance logic here: see KalmanAhrs for it),
  /// gated like the other sensors. OutsideValidity for a vertical field (no heading). With
  /// the field states the body-field estimate is taken off the reading as if exact (its
  /// uncertainty is not in S): fuse the field itself (fuse_mag_field) there.
  AidingReport<1> fuse_mag(const MagSample& m) {
    AidingReport<1> r;
    if (!initialised_ || !m.field_b_gauss.allFinite()) return r;
    Vec<3> field_b = m.field_b_gauss;
    if constexpr (kHasMagWind<State>) field_b -= b_.mean.template get<kBodyField>();
    const HeadingObservation o = observe_heading(b_.mean.template get<kAtt>(), field_b, p_.declination_rad);
    if (!std::isfinite(o.innovation)) {
      r.status = r.row_status[0] = Status::OutsideValidity;
      return r;
    }
    const double var = p_.heading_sigma_rad * p_.heading_sigma_rad;
    const Mat<1, 1> pzz{(o.J * b_.cov.template block<3, 3>(kAttIdx, kAttIdx) * o.J.transpose())(0, 0)};
    const Mat<1, 1> R{var};
    Mat<1, 1> r_eff = R;
    const Vec<1> nu{o.innovation};
    const double S = pzz(0, 0) + var;
    const Decision d = heading_gate_[0](Innovation<1>{nu, pzz, R, nu(0) * nu(0) / S, 0}, r_eff);
    r.innovation(0) = nu(0);
    r.innovation_sigma(0) = std::sqrt(S);
    r.test_ratio(0) = d.test_ratio;
    if (!d.accept)
      r.status = Status::GatedOut;
    else
      r.status = update_heading<kAtt, kGyroBias>(b_, o, var) ? Status::Accepted : Status::NumericalFailure;
    r.row_status[0] = r.status;
    return r;
  }

  /// Range finder along z_b to a flat ground. The first usable reading after initialise() or
  /// reset_ground() places the ground plane under the current estimate (down = p_z + r cos
  /// tilt; Accepted with innovation_sigma 0: nothing fused), the later ones observe the height
  /// above it. OutsideValidity beyond the range limits or the tilt limit.
  AidingReport<1> fuse_range(const RangeSample& s) {
    AidingReport<1> r;
    if (!initialised_ || !std::isfinite(s.range_m)) return r;
    const double c = TiltCosine(b_.mean.template get<kAtt>().toRotationMatrix()).value;
    if (!(s.range_m >= p_.range_min_m && s.range_m <= p_.range_max_m) || c < std::cos(p_.range_max_tilt_rad)) {
      r.status = r.row_status[0] = Status::OutsideValidity;
      return r;
    }
    if (!ground_down_m_) {
      ground_down_m_ = b_.mean.template get<kPos>().z() + s.range_m * c;
      r.status = r.row_status[0] = Status::Accepted;
      return r;
    }
    return fuse_rows(RangeToGround{*ground_down_m_}, Vec<1>(s.range_m),
                     Vec<1>(std::hypot(p_.range_noise_sigma_m, p_.range_noise_per_m * s.range_m)),
                     std::span(range_gate_));
  }

  /// Optical flow: the flow less the sensor's own gyro (the IMU's rate when the flow sensor
  /// has none) is the ground's line-of-sight rate, σ between the noise limits by quality.
  /// OutsideValidity without a ground plane (no range yet), below flow_min_height_m, at low
  /// quality or beyond flow_max_rate_radps.
  AidingReport<2> fuse_flow(const FlowSample& f) {
    AidingReport<2> r;
    if (!initialised_ || !(f.dt_s > 0.0) || !f.flow_rad.allFinite() || !std::isfinite(f.quality)) return r;
    const Vec<2> gyro = f.gyro_rad.head<2>().allFinite() ? Vec<2>(f.gyro_rad.head<2>() / f.dt_s)
                                                         : Vec<2>(omega_b_.head<2>());
    const Vec<2> z = f.flow_rad / f.dt_s - gyro;
    const double height = ground_down_m_ ? *ground_down_m_ - b_.mean.template get<kPos>().z() : 0.0;
    if (!ground_down_m_ || height < p_.flow_min_height_m || f.quality < p_.flow_min_quality ||
        z.norm() > p_.flow_max_rate_radps) {
      r.status = r.row_status[0] = r.row_status[1] = Status::OutsideValidity;
      return r;
    }
    const double q = std::min(1.0, f.quality);
    const double sigma = p_.flow_noise_max_radps - (p_.flow_noise_max_radps - p_.flow_noise_min_radps) * q;
    return fuse_rows(OpticalFlowRate{*ground_down_m_}, z, Vec<2>::Constant(sigma), std::span(flow_gates_));
  }

  /// A UWB range to the anchor at anchor_n.
  AidingReport<1> fuse_uwb(const UwbSample& s, const Vec<3>& anchor_n) {
    if (!anchor_n.allFinite()) return {};
    return fuse_rows(UwbRange{anchor_n, p_.uwb_lever_arm_b}, Vec<1>(s.range_m), Vec<1>(p_.uwb_noise_sigma_m),
                     std::span(uwb_gate_));
  }

  /// Zero velocity (the vehicle at rest, e.g. nav/rest_detector.hpp), ungated.
  AidingReport<3> fuse_zero_velocity() {
    std::array<Standard, 3> ungated;
    return fuse_rows(ZeroVelocity{}, Vec<3>::Zero(), Vec<3>::Constant(p_.zero_velocity_sigma_mps), std::span(ungated));
  }

  /// Three-axis magnetometer (with the magnetic-field states): the field in body axes, three
  /// gated rows (EKF2_MAG_GATE), never locked out (as the heading). The first usable reading
  /// after initialise() without one places the Earth's field (Accepted, innovation_sigma 0:
  /// nothing fused). No disturbance logic: a local disturbance is gated or, if it lasts,
  /// learned by the field states.
  AidingReport<3> fuse_mag_field(const MagSample& m)
    requires kHasMagWind<State>
  {
    AidingReport<3> r;
    if (!initialised_ || !m.field_b_gauss.allFinite()) return r;
    if (!earth_field_placed_) {
      place_earth_field(m.field_b_gauss);
      r.status = Status::Accepted;
      r.row_status.fill(Status::Accepted);
      return r;
    }
    return fuse_rows(MagneticField{}, m.field_b_gauss, Vec<3>::Constant(p_.mag_field_noise_gauss),
                     std::span(mag_field_gates_));
  }

  /// Multirotor drag (with the wind states): the IMU sample's rotor-plane specific force
  /// (dv/dt, x and y) against the drag of the air-relative velocity — what makes the wind
  /// observable without an airspeed sensor. For multirotors in flight only (on the ground
  /// the rotor-plane force is not drag); PX4 fuses it at about 10 Hz from averaged samples.
  AidingReport<2> fuse_drag(const ImuSample& imu)
    requires kHasMagWind<State>
  {
    if (!(imu.dt_s > 0.0) || !imu.delta_velocity_mps.allFinite()) return {};
    return fuse_rows(MultirotorDrag{p_.drag_per_s}, Vec<2>(imu.delta_velocity_mps.head<2>() / imu.dt_s),
                     Vec<2>::Constant(p_.drag_noise_sigma_mps2), std::span(drag_gates_));
  }

  /// The scales on the receiver's position and speed accuracies (1 unless adaptive).
  double gnss_position_accuracy_scale() const { return gnss_position_scale_.value(); }
  double gnss_velocity_accuracy_scale() const { return gnss_velocity_scale_.value(); }

  /// Puts the position at p_n with σ sigma_m, uncorrelated with the rest (a first fix after
  /// an unaided start: the dead-reckoned position carries no information about it); with
  /// `height` false only north and east (the barometer stays the height reference, and the
  /// ground plane and baro bias stay consistent with it).
  Status reset_position(const Vec<3>& p_n, double sigma_m, bool height = true) {
    if (!initialised_) return Status::InvalidInput;
    if (!p_n.allFinite() || !(sigma_m > 0.0) || !std::isfinite(sigma_m)) return Status::InvalidInput;
    const int n = height ? 3 : 2;
    b_.mean.template get<kPos>().head(n) = p_n.head(n);
    b_.cov.block(kPosIdx, 0, n, N).setZero();
    b_.cov.block(0, kPosIdx, N, n).setZero();
    b_.cov.block(kPosIdx, kPosIdx, n, n).diagonal().setConstant(sigma_m * sigma_m);
    return Status::Accepted;
  }

  /// Forgets the ground plane: the next usable range reading places it again (after a
  /// landing on other ground, or a reading known to have been wrong).
  void reset_ground() { ground_down_m_.reset(); }

  /// Any other measurement model on the INS state, ungated (pseudo-measurements).
  template <class Hm> UpdateReport<Hm::kDim> fuse(const Hm& h, const Vec<Hm::kDim>& z, const Mat<Hm::kDim, Hm::kDim>& R) {
    if (!initialised_) return {};
    return filter_.update(b_, h, z, R);
  }

  const Belief& belief() const { return b_; }
  bool initialised() const { return initialised_; }
  /// The bias-corrected body rate of the last IMU sample (rad/s).
  const Vec<3>& body_rate() const { return omega_b_; }
  std::optional<double> ground_down_m() const { return ground_down_m_; }
  const InsParams& params() const { return p_; }

 private:
  static State zero_state() {
    const Vec<3> z = Vec<3>::Zero();
    const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if constexpr (kHasMagWind<State>)
      return State(z, z, q, z, z, Vec<1>::Zero(), z, z, Vec<2>::Zero());
    else
      return State(z, z, q, z, z, Vec<1>::Zero());
  }

  // The Earth's field from one reading z: its strength and dip as read, m = R(q̂)(z − b̂_m),
  // its horizontal direction from the declination (u; w = e_z × u across), so the field
  // states carry the heading reference rather than the current heading estimate:
  //   m_n = A m,  A = u ũᵀ + e_z e_zᵀ  (ũ the unit horizontal direction of m: A keeps |m_h|
  //   and m_z and drops the direction), δm = −R̂ [z − b̂_m]× δθ − R̂ δb_m + R̂ n.
  // Its covariance and cross-covariances follow from J = ∂m_n/∂(δθ, δb_m) — the field is
  // known only as much as the tilt and the body bias are — plus the reading's noise and the
  // declination's σ across.
  void place_earth_field(const Vec<3>& field_b)
    requires kHasMagWind<State>
  {
    const Mat<3, 3> R = b_.mean.template get<kAtt>().toRotationMatrix();
    const Vec<3> corrected_b = field_b - b_.mean.template get<kBodyField>();
    const Vec<3> m = R * corrected_b;
    const double h = m.head<2>().norm();
    const Vec<3> u(std::cos(p_.declination_rad), std::sin(p_.declination_rad), 0.0);
    const Vec<3> w = Vec<3>::UnitZ().cross(u);
    const Vec<3> u_read = h > 0.0 ? Vec<3>(m.x() / h, m.y() / h, 0.0) : u;
    const Mat<3, 3> A = u * u_read.transpose() + Vec<3>::UnitZ() * Vec<3>::UnitZ().transpose();
    b_.mean.template get<kEarthField>() = Vec<3>(h * u.x(), h * u.y(), m.z());
    Mat<3, N> J = Mat<3, N>::Zero();  // ∂m_n/∂δx
    J.template middleCols<3>(kAttIdx) = -A * R * so3::hat<double>(corrected_b);
    J.template middleCols<3>(kBodyFieldIdx) = -A * R;
    const Mat<3, N> cross = J * b_.cov;  // cov(m_n, x) before the reset: m_n's own rows are not in J
    const double noise = p_.mag_field_noise_gauss * p_.mag_field_noise_gauss;
    const double across = p_.declination_sigma_rad * h;
    b_.cov.template middleRows<3>(kEarthFieldIdx) = cross;
    b_.cov.template middleCols<3>(kEarthFieldIdx) = cross.transpose();
    b_.cov.template block<3, 3>(kEarthFieldIdx, kEarthFieldIdx) =
        cross * J.transpose() + noise * A * A.transpose() + across * across * w * w.transpose();
    earth_field_placed_ = true;
  }

  // From the rows fused (or gated: an outlier is evidence too): Pzz = S − R.
  void learn_scale(AccuracyScale& scale, const AidingReport<3>& r, const Vec<3>& sigma_reported) {
    const double s = scale.value();
    for (int i = 0; i < 3; ++i)
      if (r.row_status[i] == Status::Accepted || r.row_status[i] == Status::GatedOut) {
        const double R = s * s * sigma_reported(i) * sigma_reported(i);
        scale.learn(r.innovation(i), r.innovation_sigma(i) * r.innovation_sigma(i) - R, sigma_reported(i));
      }
  }

  template <int M> static std::array<ChiSquareGate, M> gates(double sigma, int lockout_after) {
    std::array<ChiSquareGate, M> g;
    g.fill(ChiSquareGate(GateOptions{.sigma = sigma, .lockout_after = lockout_after}));
    return g;
  }

  // The rows of h as sequential scalars through their own policies (policies[i]), linearised
  // once, each later row conditioned on those fused before it (filters/measurement_update.hpp:
  // exact for linear models; GNSS, baro and ZUPT are, the others nearly so at the sample's
  // scale); the belief changes only when a row is fused and none failed. Out ≥ Hm::kDim rows
  // are reported, those beyond the model's OutsideValidity (GNSS without its height).
  template <int Out = 0, class Hm, class Policy>
  AidingReport<(Out ? Out : Hm::kDim)> fuse_rows(const Hm& h, const Vec<Hm::kDim>& z, const Vec<Hm::kDim>& sigma,
                                               std::span<Policy, Hm::kDim> policies) {
    constexpr int M = Hm::kDim;
    AidingReport<(Out ? Out : M)> r;
    if (!initialised_ || !z.allFinite() || !sigma.allFinite() || !(sigma.array() > 0.0).all()) return r;
    for (int i = M; i < (Out ? Out : M); ++i) r.row_status[i] = Status::OutsideValidity;
    const Mat<M, M> R = sigma.array().square().matrix().asDiagonal();
    const SequentialReport<M> u = filter_.update_sequential(b_, h, z, R, policies);
    r.status = u.status;
    for (int i = 0; i < M; ++i) {
      // Whitened by the diagonal R: ν = σ ν̃, S = σ² s̃.
      r.row_status[i] = u.status == Status::NumericalFailure || u.status == Status::InvalidInput ? u.status
                                                                                                 : u.row_status[i];
      r.innovation(i) = sigma(i) * u.innovation(i);
      r.innovation_sigma(i) = sigma(i) * std::sqrt(u.innovation_variance(i));
      r.test_ratio(i) = u.test_ratio(i);
    }
    return r;
  }

  InsParams p_;
  Filter filter_;
  std::array<ChiSquareGate, 3> gnss_pos_gates_, gnss_vel_gates_;
  std::array<ChiSquareGate, 1> baro_gate_, heading_gate_, range_gate_;
  std::array<ChiSquareGate, 2> flow_gates_;
  std::array<ChiSquareGate, 1> uwb_gate_;
  std::array<ChiSquareGate, 3> mag_field_gates_;
  std::array<ChiSquareGate, 2> drag_gates_;
  AccuracyScale gnss_position_scale_, gnss_velocity_scale_;
  Belief b_{zero_state(), Mat<N, N>::Identity()};
  Vec<3> omega_b_ = Vec<3>::Zero();
  std::optional<double> ground_down_m_;
  bool earth_field_placed_ = false;
  bool initialised_ = false;
};

using InsEkf = InsFilter<Ekf<InsMechanisation>>;
using InsUkf = InsFilter<Ukf<InsMechanisation>>;
using InsMagWindEkf = InsFilter<Ekf<InsMagWindMechanisation>>;
using InsMagWindUkf = InsFilter<Ukf<InsMagWindMechanisation>>;

// The four are compiled in the library (src/nav/ins_filter_*.cpp). A program built without
// optimisation links them instead of instantiating them again (the heaviest code of the
// library to compile: this is what keeps the sanitized test build fast); an optimised one
// still instantiates what it inlines. Build against the library with the Eigen settings and
// instruction set it was built with (as for any compiled Eigen code).
extern template class InsFilter<Ekf<InsMechanisation>>;
extern template class InsFilter<Ukf<InsMechanisation>>;
extern template class InsFilter<Ekf<InsMagWindMechanisation>>;
extern template class InsFilter<Ukf<InsMagWindMechanisation>>;

}  // namespace uavkf::nav
