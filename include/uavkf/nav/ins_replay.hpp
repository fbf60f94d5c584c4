#pragma once
// Running the INS over a recorded FlightLog (a PX4 ULog or replay CSV set, or a simulated
// log): every aiding sample is fused at the IMU sample that follows its time of validity,
// and every update's innovation and test ratio go into per-sensor statistics — the
// consistency evidence a real flight gives without truth.
//
// Horizontal velocity is observed by GNSS and optical flow; without either for
// `unaided_after_s`, like PX4 EKF2's fake fusion while unaided, a weak zero-velocity
// pseudo-measurement (σ = `unaided_velocity_sigma_mps` every `unaided_interval_s`, whatever
// the IMU rate) keeps it bounded. At rest on the
// ground — the IMU's rest detector and a range finder reading below `on_ground_range_m` —
// the velocity is zero (ZUPT); the IMU alone cannot tell rest from steady straight flight,
// so a log without a range finder gets no ZUPT. GNSS fixes with a reported horizontal accuracy
// worse than `gnss_max_horizontal_accuracy_m` are not used (placeholder values before the
// first fix). GNSS outages can be cut into a log to measure how far the estimate drifts.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/fdi/aid_exclusion.hpp"
#include "uavkf/nav/ins/ins_filter.hpp"
#include "uavkf/nav/rest_detector.hpp"

namespace uavkf::nav {

/// A time window [start_s, end_s) of the log without GNSS.
struct TimeWindow {
  double start_s, end_s;
};

struct InsReplayOptions {
  /// Real-flight defaults: PX4 EKF2's default noise (EKF2_GYR_NOISE 0.015 rad/s,
  /// EKF2_ACC_NOISE 0.35 m/s² per 250 Hz sample → densities σ·√dt), barometric height (as
  /// EKF2 by default: real receivers' heights wander), looser baro and heading σ, and the
  /// receiver's accuracy scale learned from the innovations.
  InsParams ins = [] {
    InsParams p;
    p.gyro_noise_density = 0.015 * std::sqrt(1.0 / 250.0);
    p.accel_noise_density = 0.35 * std::sqrt(1.0 / 250.0);
    return p;
  }();
  /// The sources (each INS takes those it has): params and the rows' policies.
  InsAids aids = [] {
    InsAids a;
    a.get<GnssAid>().params.height = false;
    a.get<GnssAid>().params.accuracy_adaptive = true;
    a.get<BaroAid>().params.noise_sigma_m = 1.0;
    a.get<MagHeadingAid>().params.sigma_rad = 0.1;
    return a;
  }();
  double gnss_max_horizontal_accuracy_m = 50.0;
  double unaided_after_s = 5.0;
  double unaided_velocity_sigma_mps = 3.0;
  double unaided_interval_s = 0.2;
  bool use_range = true, use_flow = true, use_mag = true, zero_velocity_at_rest = true;
  /// The 24-state INS (InsMagWindEkf): the three-axis magnetometer instead of the heading,
  /// and the wind from the multirotor's drag, fused from the IMU averaged over
  /// drag_interval_s while airborne: not at rest and, by the range finder, off the ground —
  /// without one, airborne_height_m above the height where the replay began.
  bool mag_wind_states = false;
  double drag_interval_s = 0.1;
  double airborne_height_m = 1.0;
  RestDetectorParams rest{.gyro_radps = 0.03, .accel_mps2 = 0.5, .time_s = 1.0};
  double on_ground_range_m = 0.3;
  std::vector<TimeWindow> gnss_outages;
  /// The longest IMU interval integrated, s. A sample whose own interval (dt_s) or whose step
  /// from the sample before it (t_s) is not finite, ≤ 0 or longer is a gap: not integrated (nor
  /// any aiding fused at it), counted in InsReplayResult::imu_gaps. 1 s is a hundred times the
  /// interval of a 100 Hz IMU, the slowest a UAV's is logged at, and longer than a logger's
  /// dropouts (tens to hundreds of ms), while a wrapped 32-bit microsecond counter or a garbage
  /// time gives thousands of seconds (2³² µs = 4,295 s); over it one strapdown step (a single
  /// rotation vector and velocity increment) and the covariance's first-order discretisation no
  /// longer describe the motion.
  double max_imu_interval_s = 1.0;
  /// Keep the covariance of position, velocity and attitude at every track point, in
  /// InsReplayResult::track_cov_pva (648 bytes per IMU sample: for scoring against a simulated
  /// flight's truth).
  bool track_covariance = false;
  /// Also smooth the track (nav/ins_smoother.hpp): InsReplayResult::smoothed_track.
  bool smooth = false;
  /// Keep every update's normalised innovation (InnovationStats::series: 32 bytes per aiding
  /// update), for the residual tests of fdi/ (`uavkf replay --fdi`).
  bool record_innovations = false;
  /// Online fault handling per aiding channel (fdi/aid_exclusion.hpp; off by default): a
  /// residual test on each channel of the sources that read a stream (GNSS position and
  /// velocity, baro, mag, range, flow, UWB), its thresholds from the stream's mean rate over the
  /// log; a channel whose test alarms is excluded (or, with FaultResponse::ScaleNoise, fused with
  /// its R scaled) until it looks healthy again. InsReplayResult::fault_intervals lists them.
  std::optional<fdi::AidExclusionOptions> fault_exclusion;
};

/// A channel declared faulty by InsReplayOptions::fault_exclusion: excluded (or R-scaled)
/// from the alarm at start_s to its re-admission at end_s (NaN: still faulty at the end).
struct FaultInterval {
  std::string channel;
  double start_s = NAN, end_s = NAN;
  int alarms = 0;  ///< the test's alarms inside the interval, the first included
};

/// One update's innovation of a channel, each row as νᵢ/σᵢ (σᵢ² = the row's S when it was
/// fused, sequentially: N(0, 1) and uncorrelated for a consistent filter); NaN for a row the
/// update did not process.
struct NormalisedInnovation {
  double t_s;  ///< the aiding sample's time of validity
  Vec<3> rows = Vec<3>::Constant(NAN);
};

/// Innovation statistics of one sensor.
struct InnovationStats {
  std::string sensor;
  int samples = 0;  ///< offered to the filter
  int accepted = 0;
  int rejected = 0;                          ///< gated out
  std::vector<double> test_ratios;           ///< one per update (NIS / gate threshold)
  std::vector<double> normalised_sq;         ///< νᵢ²/Sᵢᵢ per axis, pooled
  std::vector<double> innovation_sq;         ///< νᵢ² per axis, pooled (for the RMS in units)
  int rows = 0;                              ///< the channel's rows per update (once it has one)
  std::vector<NormalisedInnovation> series;  ///< with InsReplayOptions::record_innovations
  double test_ratio_median() const;
  double test_ratio_max() const;
  double fraction_test_ratio_below_1() const;
  double normalised_innovation_rms() const;  ///< √mean(ν²/S): 1 for a consistent filter
  double innovation_rms() const;             ///< √mean(ν²), the sensor's unit
};

/// The estimate at one IMU sample: 96 bytes (the quaternion 16-byte aligned). Its covariance
/// and the 24-state INS's wind are beside the track (InsReplayResult::track_cov_pva,
/// track_wind_ne), kept only when asked for.
struct InsTrackPoint {
  double t_s;
  Vec<3> p_n, v_n;
  Eigen::Quaterniond q_nb;
};

/// The IMU samples the replay did not integrate for their interval
/// (InsReplayOptions::max_imu_interval_s).
struct ImuGaps {
  int count = 0;
  /// The log time they span, each from the sample before it (a garbage time counts its jump).
  double seconds = 0.0;
  double longest_s = 0.0;  ///< the longest finite interval refused (a dt_s or a step)
  double first_s = NAN;    ///< the first one's time; NaN: none
};

/// Per stream the replay reads, the samples it skipped because a value it reads is NaN or
/// infinite: neither fused nor integrated, nor used to start the filter. The values: the IMU's
/// t_s, delta_angle_rad, delta_velocity_mps (its dt_s is an interval: ImuGaps); GNSS t_s, p_n,
/// v_n, the horizontal and speed accuracies (and the vertical one when its height is fused);
/// flow t_s, dt_s, flow_rad, quality (not its own gyro: the IMU's rate stands in); the others'
/// t_s and their reading.
struct NonFiniteSamples {
  int imu = 0, gnss = 0, baro = 0, mag = 0, range = 0, flow = 0, uwb = 0;
  int total() const { return imu + gnss + baro + mag + range + flow + uwb; }
};

/// The first fix after a cut-out GNSS outage: how far the dead-reckoned estimate was.
struct OutageReturn {
  TimeWindow outage;
  double fix_s = NAN;                    ///< NaN: no fix came back
  double horizontal_innovation_m = NAN;  ///< |ν_NE| of that fix against the estimate
};

struct InsReplayResult {
  /// One per channel of every registered source (InsAids), in its order: "gnss position",
  /// "gnss velocity", "baro", "mag" (heading), "mag field" (three-axis), "drag", "range",
  /// "flow", "uwb", "zero velocity"
  std::vector<InnovationStats> sensors;
  std::vector<InsTrackPoint> track;  ///< one per IMU sample integrated
  /// With options.track_covariance, one per track point: the covariance of position, velocity
  /// and attitude (the first nine tangent dofs: δp, δv, δθ with q = q̂ ⊞ δθ); empty without.
  std::vector<Mat<9, 9>> track_cov_pva;
  /// With the 24-state INS (options.mag_wind_states), one per track point: the wind, north and
  /// east, m/s; empty with the 16-state INS.
  std::vector<Vec<2>> track_wind_ne;
  /// With options.smooth: the RTS-smoothed track at the smoother's epochs (the IMU samples
  /// whose updates changed the belief; their times are those of track points), in
  /// `smoothing_segments` segments (a position reset starts one); its covariances and wind
  /// beside it as for `track`.
  std::vector<InsTrackPoint> smoothed_track;
  std::vector<Mat<9, 9>> smoothed_cov_pva;
  std::vector<Vec<2>> smoothed_wind_ne;
  int smoothing_segments = 0;
  /// The fix that placed the position (reset to it, not fused: the INS had none); -1: none.
  double gnss_position_reset_s = -1.0;
  /// The first fix fused after it (its position rows accepted by the filter); -1: none.
  double first_gnss_fix_s = -1.0;
  ImuGaps imu_gaps;
  NonFiniteSamples non_finite;
  std::vector<OutageReturn> outage_returns;      ///< one per options.gnss_outages
  Vec<3> earth_field_n = Vec<3>::Constant(NAN);  ///< gauss, at the end; with the 24-state INS only
  std::vector<FaultInterval> fault_intervals;    ///< with options.fault_exclusion, in order of start
  const InnovationStats* find(const std::string& sensor) const;
};

/// The filter starts (levelled, headed by the first finite magnetometer reading, its baro bias
/// from the first finite barometer reading) on the first IMU sample that is finite with an
/// interval in (0, max_imu_interval_s]. Throws std::invalid_argument when the log has no IMU
/// sample to start on (saying how many were non-finite or had a bad interval), when that
/// sample or the magnetometer reading cannot level or head the filter (saying which and why),
/// or with fault_exclusion for a channel's rate no threshold can be set for at its
/// false-alarm rate (the channel named).
InsReplayResult replay_ins(const FlightLog& log, const InsReplayOptions& options = {});

}  // namespace uavkf::nav
