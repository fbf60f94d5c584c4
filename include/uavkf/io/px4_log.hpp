#pragma once
// A PX4 flight (a ULog, io/ulog.hpp) as a FlightLog. PX4's uORB topics are already in NED/FRD
// and SI units (PX4-Autopilot msg/*.msg); each stream takes the first topic of its list that
// has data, its lowest instance (multi_id) with data, and t in s since boot (timestamp · 1e-6).
// Where PX4 changed a message, the field names and types in the log decide:
//   imu    sensor_combined: gyro_rad, accelerometer_m_s2; dt = gyro_integral_dt (uint32 µs, or
//          float s in older PX4); deltas = gyro · gyro_integral_dt and accel ·
//          accelerometer_integral_dt; t = timestamp (the gyro sample)
//   mag    vehicle_magnetometer.magnetometer_ga (calibrated, body frame); else sensor_mag x y z
//          (uncalibrated); else sensor_combined.magnetometer_ga (older PX4: each row repeats
//          the latest sample, a new one when timestamp + magnetometer_timestamp_relative grows)
//   baro   vehicle_air_data.baro_alt_meter; else sensor_combined.baro_alt_meter (older PX4,
//          as for mag); altitude_m is the height above the first reading (baro_reference_m)
//   gnss   vehicle_gps_position, else sensor_gps: lat/lon/alt as int32 1e-7 deg, 1e-7 deg, mm
//          (older) or as double latitude_deg, longitude_deg, altitude_msl_m (newer); eph, epv,
//          s_variance_m_s (PX4 documents it as the speed accuracy in m/s, not a variance) and
//          vel_n/e/d_m_s. Only 3D fixes with a valid velocity (fix_type ≥ 3, vel_ned_valid)
//          are kept. p_n is NED in the local tangent plane at the first kept fix (gnss_origin_*):
//          WGS-84 geodetic → ECEF → NED, exact at any distance (Groves, "Principles of GNSS,
//          Inertial, and Multisensor Integrated Navigation Systems", 2nd ed., ch. 2); so p_n.z
//          is −(alt − alt of the origin) near the origin.
//   range  distance_sensor.current_distance of a downward sensor (orientation 25, PX4's
//          ROTATION_DOWNWARD_FACING, where logged), readings inside [min, max]_distance only
//   flow   sensor_optical_flow (pixel_flow, delta_angle, integration_timespan_us; rows without
//          delta_angle_available left out), else optical_flow (pixel_flow_x/y_integral,
//          gyro_x/y/z_rate_integral, integration_timespan); quality / 255; rows with no
//          integration time left out. PX4's sign convention (a right-handed rotation about a
//          body axis gives positive flow) is the FlightLog's.
// Aiding samples: t_s = timestamp_sample where logged and non-zero (the time of validity),
// t_received_s = timestamp (publication); without timestamp_sample both are the timestamp.
// PX4's own latency parameters (EKF2_*_DELAY) are not applied.
//
// Screening (hostile or corrupt logs; each change counted in Px4Log::warnings): every stream,
// the IMU's and PX4's estimate included, is sorted by t_s. A sample stamped before an earlier
// one stays and the stream is stable-sorted (PX4 logs have equal stamps, kept in order; one
// future stamp must not make every later sample late). A sample stamped more than 1 h outside
// the IMU's time span, or an IMU sample more than 1 h from both its neighbours, is dropped, as
// is one with a non-finite value (NaN/inf), a baro or GNSS altitude of |alt| ≥ 1e5 m (PX4
// writes 3e38 for unset), a latitude beyond ±90° or longitude beyond ±180°, or an IMU
// integration time below 0. So the streams hold finite values only; the height and GNSS
// references are their first samples in time after screening.
//
// PX4's onboard estimate goes into Px4Estimate, which the FlightLog has no place for:
// vehicle_attitude.q (body → NED) and vehicle_local_position x y z vx vy vz (NED from the
// EKF2 origin, ref_lat/ref_lon/ref_alt: not the GNSS origin above; NaN where its xy_valid,
// z_valid, v_xy_valid or v_z_valid flag is 0).
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "uavkf/core/types.hpp"
#include "uavkf/data/flight_log.hpp"
#include "uavkf/io/ulog.hpp"

namespace uavkf::io {

struct Px4AttitudeSample {
  double t_s;
  Eigen::Quaterniond q_nb;  ///< body → NED
};

struct Px4PositionSample {
  double t_s;
  Vec<3> p_n;  ///< m, NED from the EKF2 origin
  Vec<3> v_n;  ///< m/s
};

struct Px4Estimate {
  std::vector<Px4AttitudeSample> attitude;
  std::vector<Px4PositionSample> local_position;
};

struct Px4Log {
  FlightLog log;
  Px4Estimate estimate;
  std::vector<std::string> sources;  ///< where each stream came from: "imu: sensor_combined"
  std::vector<std::string> missing;  ///< "no GNSS", "no barometer", ...
  /// What screening changed, per stream and reason: "gnss: 2 samples dropped (non-finite
  /// values)", "baro: 1 samples out of time order (stable-sorted by time)", a declination
  /// refused. Empty for a sound log.
  std::vector<std::string> warnings;
  /// The first baro_alt_meter in time that is finite and plausible (|alt| < 1e5 m).
  double baro_reference_m = std::numeric_limits<double>::quiet_NaN();
  double gnss_origin_lat_deg = std::numeric_limits<double>::quiet_NaN();
  double gnss_origin_lon_deg = std::numeric_limits<double>::quiet_NaN();
  double gnss_origin_alt_m = std::numeric_limits<double>::quiet_NaN();  ///< AMSL
  /// The magnetic declination PX4 used (parameter EKF2_MAG_DECL, degrees east; PX4 stores
  /// its World Magnetic Model lookup there); NaN when the log has no such parameter or its
  /// value is not finite within [-180, 180] (then a warning says so).
  double mag_declination_deg = std::numeric_limits<double>::quiet_NaN();
};

/// Converts a read ULog; `source` names it in errors and in FlightLog::source. Throws
/// FormatError "SOURCE: topic T has no column C" for a topic that lacks a field it needs.
Px4Log px4_flight_log(const UlogFile& ulog, const std::string& source);

/// read_ulog and px4_flight_log.
Px4Log read_px4_log(const std::filesystem::path& file, const UlogOptions& options = {});

}  // namespace uavkf::io
