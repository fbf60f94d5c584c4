#pragma once
// The core of the error-state INS: the belief on the mechanisation's state, its
// initialisation (levelling, TRIAD heading), the strapdown prediction by the IMU's delta
// angles and velocities, resets, and the sequential row fusion every aiding source goes
// through (fuse_rows). The filter is a strategy: Ekf (error-state EKF, analytic Jacobians)
// or Ukf (UKF on the same manifold models) of InsMechanisation or InsMagWindMechanisation.
//
// Every aiding sample is fused as sequential scalars (PX4 EKF2's per-axis fusion), linearised
// once, each row conditioned on those before it and corrected through its own policy (by
// default a gate in σ as EKF2's *_GATE parameters, with the gate's lock-out recovery after a
// number of rejections of that axis in a row, so a receiver that comes back after an outage
// is accepted again); a sample is fused whole or not at all, and every row's innovation,
// predicted σ and test ratio come back in an AidingReport.
#include <cmath>
#include <numbers>
#include <optional>
#include <span>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/filters/ekf.hpp"
#include "uavkf/filters/ukf.hpp"
#include "uavkf/nav/attitude_models.hpp"
#include "uavkf/nav/ins/aid_source.hpp"
#include "uavkf/nav/ins/mechanisation.hpp"

namespace uavkf::nav {

/// The core's parameters, units in the names (each aiding source has its own). The IMU
/// defaults are the simulator's MEMS IMU (sim::mems_imu) with margin for its scale-factor and
/// misalignment errors, which the filter does not model.
struct InsParams {
  double gyro_noise_density = 3e-4;      ///< rad/s/√Hz
  double accel_noise_density = 5e-3;     ///< m/s²/√Hz
  double gyro_bias_random_walk = 3e-5;   ///< rad/s²/√Hz
  double accel_bias_random_walk = 4e-4;  ///< m/s³/√Hz
  double baro_bias_random_walk = 0.02;   ///< m/√s
  double initial_tilt_sigma_rad = 0.05;
  double initial_heading_sigma_rad = 0.2;
  double initial_velocity_sigma_mps = 0.5;
  double initial_gyro_bias_sigma_radps = 0.02;
  double initial_accel_bias_sigma_mps2 = 0.5;
  double initial_baro_bias_sigma_m = 2.0;
  /// The magnetic declination of the place: the TRIAD heading, and the magnetometer sources'.
  double declination_rad = 0.0;
  // InsMagWindState only: random walks as PX4 EKF2's (EKF2_MAG_E_NOISE / _B_NOISE as
  // densities at its 100 Hz filter rate; EKF2_WIND_NSD is 0.05: light turbulence at low
  // height needs more), and the initial σ of the body field and the wind.
  double earth_field_random_walk = 1e-4;        ///< gauss/√s
  double body_field_random_walk = 1e-5;         ///< gauss/√s
  double wind_random_walk = 0.1;                ///< m/s/√s
  double initial_body_field_sigma_gauss = 0.1;  ///< hard iron left after calibration
  double initial_wind_sigma_mps = 5.0;
  double gravity_mps2 = 9.80665;
};

template <class Filter>
class InsCore {
 public:
  using State = typename Filter::State;
  static_assert(InsStateLayout<State>, "an INS filter runs on BasicInsMechanisation");
  static constexpr int N = kDof<State>;
  using Belief = Gaussian<State>;

  explicit InsCore(InsParams p = {})
      : p_(p),
        filter_(BasicInsMechanisation<State>{.gravity_mps2 = p.gravity_mps2,
                                             .gyro_noise_density = p.gyro_noise_density,
                                             .accel_noise_density = p.accel_noise_density,
                                             .gyro_bias_random_walk = p.gyro_bias_random_walk,
                                             .accel_bias_random_walk = p.accel_bias_random_walk,
                                             .baro_bias_random_walk = p.baro_bias_random_walk,
                                             .earth_field_random_walk = p.earth_field_random_walk,
                                             .body_field_random_walk = p.body_field_random_walk,
                                             .wind_random_walk = p.wind_random_walk}) {}

  /// Levelling on one (still) IMU sample and heading on a magnetometer reading (TRIAD),
  /// position p_n with σ position_sigma_m (a first fix, or the origin with a large σ), and
  /// the barometer's bias b = reading + p_z (non-zero for a barometer zeroed elsewhere).
  Status initialise(const ImuSample& imu, const Vec<3>* mag_b, const Vec<3>& p_n, double position_sigma_m,
                    double baro_bias_m = 0.0);

  /// Initialisation at a given attitude with its heading σ (in-flight alignment: a heading
  /// from elsewhere, or none with σ = π), tilt σ from the parameters.
  Status initialise(const Eigen::Quaterniond& q_nb, double heading_sigma_rad, const Vec<3>& p_n,
                    double position_sigma_m, double baro_bias_m = 0.0,
                    const Vec<3>& omega_b = Vec<3>::Zero());

  /// One IMU sample: the strapdown prediction over its dt.
  Status predict(const ImuSample& imu);

  /// Puts the position at p_n with σ sigma_m, uncorrelated with the rest (a first fix after
  /// an unaided start: the dead-reckoned position carries no information about it); with
  /// `height` false only north and east (the barometer stays the height reference, and the
  /// ground plane and baro bias stay consistent with it).
  Status reset_position(const Vec<3>& p_n, double sigma_m, bool height = true);

  /// The flat ground under the vehicle at down-position ground_down_m (no terrain state): the
  /// range finder places it (aid/range.hpp), optical flow needs it.
  std::optional<double> ground_down_m() const { return ground_down_m_; }
  void place_ground(double down_m) { ground_down_m_ = down_m; }
  /// Forgets the ground plane: the next usable range reading places it again (after a
  /// landing on other ground, or a reading known to have been wrong).
  void reset_ground() { ground_down_m_.reset(); }

  /// Any other measurement model on the INS state, ungated (pseudo-measurements).
  template <class Hm>
  UpdateReport<Hm::kDim> fuse(const Hm& h, const Vec<Hm::kDim>& z, const Mat<Hm::kDim, Hm::kDim>& R) {
    if (!initialised_) {
      UpdateReport<Hm::kDim> r;  // Status::InvalidInput, nothing fused
      r.innovation.setZero();
      r.S.setZero();
      return r;
    }
    return filter_.update(b_, h, z, R);
  }

  // The rows of h as sequential scalars through their own policies (policies[i]), linearised
  // once, each later row conditioned on those fused before it (filters/measurement_update.hpp:
  // exact for linear models; GNSS, baro and ZUPT are, the others nearly so at the sample's
  // scale); the belief changes only when a row is fused and none failed. Out ≥ Hm::kDim rows
  // are reported, those beyond the model's OutsideValidity (GNSS without its height).
  template <int Out = 0, class Hm, class Policy>
  AidingReport<(Out ? Out : Hm::kDim)> fuse_rows(const Hm& h, const Vec<Hm::kDim>& z,
                                                 const Vec<Hm::kDim>& sigma,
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
      r.row_status[i] = u.status == Status::NumericalFailure || u.status == Status::InvalidInput
                            ? u.status
                            : u.row_status[i];
      r.innovation(i) = sigma(i) * u.innovation(i);
      r.innovation_sigma(i) = sigma(i) * std::sqrt(u.innovation_variance(i));
      r.test_ratio(i) = u.test_ratio(i);
    }
    return r;
  }

  const Belief& belief() const { return b_; }
  /// For the sources whose updates are not rows of a model (the heading, the field placement).
  Belief& mutable_belief() { return b_; }
  bool initialised() const { return initialised_; }
  /// The bias-corrected body rate of the last IMU sample (rad/s).
  const Vec<3>& body_rate() const { return omega_b_; }
  const InsParams& params() const { return p_; }

  /// The core's part of the estimator's state (nav/ins/ins_filter.hpp: InsFilterState).
  struct CoreState {
    Belief belief;
    Vec<3> body_rate_radps;
    std::optional<double> ground_down_m;
    bool initialised;
  };
  CoreState core_state() const { return {b_, omega_b_, ground_down_m_, initialised_}; }
  void set_core_state(const CoreState& s) {
    b_ = s.belief;
    omega_b_ = s.body_rate_radps;
    ground_down_m_ = s.ground_down_m;
    initialised_ = s.initialised;
  }

 private:
  template <InsBlock B>
  auto block() {
    return b_.cov.template block<B.dof, B.dof>(B.offset, B.offset);
  }

  static State zero_state() {
    const Vec<3> z = Vec<3>::Zero();
    const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if constexpr (kHasMagWind<State>)
      return State(z, z, q, z, z, Vec<1>::Zero(), z, z, Vec<2>::Zero());
    else
      return State(z, z, q, z, z, Vec<1>::Zero());
  }

  InsParams p_;
  Filter filter_;
  Belief b_{zero_state(), Mat<N, N>::Identity()};
  Vec<3> omega_b_ = Vec<3>::Zero();
  std::optional<double> ground_down_m_;
  bool initialised_ = false;
};

// Out of the class, not inline: the library's explicit instantiations compile them once
// (src/nav/ins_filter_*.cpp, declared extern in nav/ins/ins_filter.hpp).
template <class Filter>
Status InsCore<Filter>::initialise(const ImuSample& imu, const Vec<3>* mag_b, const Vec<3>& p_n,
                                   double position_sigma_m, double baro_bias_m) {
  if (!(imu.dt_s > 0.0)) return Status::InvalidInput;
  const std::optional<Eigen::Quaterniond> q =
      attitude_from_accel_mag(Vec<3>(imu.delta_velocity_mps / imu.dt_s), mag_b, p_.declination_rad);
  if (!q) return Status::InvalidInput;
  const double heading = mag_b ? p_.initial_heading_sigma_rad : std::numbers::pi;
  return initialise(*q, heading, p_n, position_sigma_m, baro_bias_m, imu.delta_angle_rad / imu.dt_s);
}

template <class Filter>
Status InsCore<Filter>::initialise(const Eigen::Quaterniond& q_nb, double heading_sigma_rad,
                                   const Vec<3>& p_n, double position_sigma_m, double baro_bias_m,
                                   const Vec<3>& omega_b) {
  if (!q_nb.coeffs().allFinite() || !p_n.allFinite() || !(position_sigma_m > 0.0) ||
      !(heading_sigma_rad > 0.0) || !std::isfinite(baro_bias_m) || !omega_b.allFinite())
    return Status::InvalidInput;
  b_.mean = zero_state();
  b_.mean.template get<kPos>() = p_n;
  b_.mean.template get<kAtt>() = q_nb.normalized();
  b_.mean.template get<kBaroBias>() = Vec<1>(baro_bias_m);
  b_.cov.setZero();
  block<kPos>().diagonal().setConstant(position_sigma_m * position_sigma_m);
  block<kVel>().diagonal().setConstant(p_.initial_velocity_sigma_mps * p_.initial_velocity_sigma_mps);
  const double tilt = p_.initial_tilt_sigma_rad * p_.initial_tilt_sigma_rad;
  const Vec<3> down_b = q_nb.conjugate() * Vec<3>::UnitZ();
  block<kAtt>() = tilt * Mat<3, 3>::Identity() +
                  (heading_sigma_rad * heading_sigma_rad - tilt) * down_b * down_b.transpose();
  block<kGyroBias>().diagonal().setConstant(p_.initial_gyro_bias_sigma_radps *
                                            p_.initial_gyro_bias_sigma_radps);
  block<kAccelBias>().diagonal().setConstant(p_.initial_accel_bias_sigma_mps2 *
                                             p_.initial_accel_bias_sigma_mps2);
  block<kBaroBias>()(0, 0) = p_.initial_baro_bias_sigma_m * p_.initial_baro_bias_sigma_m;
  if constexpr (kHasMagWind<State>) {
    // The Earth's field is unknown until a reading places it (aid/mag_field.hpp).
    block<kEarthField>().diagonal().setConstant(1.0);
    block<kBodyField>().diagonal().setConstant(p_.initial_body_field_sigma_gauss *
                                               p_.initial_body_field_sigma_gauss);
    block<kWind>().diagonal().setConstant(p_.initial_wind_sigma_mps * p_.initial_wind_sigma_mps);
  }
  omega_b_ = omega_b;
  ground_down_m_.reset();
  initialised_ = true;
  return Status::Accepted;
}

template <class Filter>
Status InsCore<Filter>::predict(const ImuSample& imu) {
  if (!initialised_) return Status::InvalidInput;
  if (!(imu.dt_s > 0.0) || !imu.delta_angle_rad.allFinite() || !imu.delta_velocity_mps.allFinite())
    return Status::InvalidInput;
  filter_.model.delta_angle = imu.delta_angle_rad;
  filter_.model.delta_velocity = imu.delta_velocity_mps;
  const Status s = filter_.predict(b_, imu.dt_s);
  if (s == Status::Accepted) omega_b_ = imu.delta_angle_rad / imu.dt_s - b_.mean.template get<kGyroBias>();
  return s;
}

template <class Filter>
Status InsCore<Filter>::reset_position(const Vec<3>& p_n, double sigma_m, bool height) {
  if (!initialised_) return Status::InvalidInput;
  if (!p_n.allFinite() || !(sigma_m > 0.0) || !std::isfinite(sigma_m)) return Status::InvalidInput;
  const int n = height ? 3 : 2;
  b_.mean.template get<kPos>().head(n) = p_n.head(n);
  b_.cov.block(kPos.offset, 0, n, N).setZero();
  b_.cov.block(0, kPos.offset, N, n).setZero();
  b_.cov.block(kPos.offset, kPos.offset, n, n).diagonal().setConstant(sigma_m * sigma_m);
  return Status::Accepted;
}

}  // namespace uavkf::nav
