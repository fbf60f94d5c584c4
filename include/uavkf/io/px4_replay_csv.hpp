#pragma once
// The "optical flow" flight of PX4's EKF replay sample set (PX4 ecl repository, BSD-3-Clause):
// a real 327 s multicopter flight as one CSV file per sensor, time_us in µs since boot, NED
// navigation frame, FRD body frame (../shared/data/px4_replay_optical_flow and its README):
//   imu_data.csv   time_us, gyro_dt, del_ang_0..2, accel_dt, del_vel_0..2
//                  (rad and m/s integrated over gyro_dt and accel_dt s)
//   baro_data.csv  time_us, height (m)
//   gps_data.csv   a comment "# start_index=N; refLLH=[lat, lon, h]", then time_us, pos_error,
//                  spd_error, hgt_error, pos_ned_0..2, vel_ned_0..2 (m, m/s; NED from refLLH)
//   mag_data.csv   time_us, field_ga_0..2 (gauss, body frame)
//   flow_data.csv  time_us, qual (0..1), flowX, flowY (flow rates, rad/s), bodyX, bodyY
//                  (the flow sensor's gyro rates, rad/s)
//   rng_data.csv   time_us, dist (m)
// read_px4_replay_csv returns the FlightLog of the files present, with t_s = t_received_s =
// time_us · 1e-6 (the files record no latencies):
//   imu    dt_s = gyro_dt, deltas as logged, gyro = del_ang / gyro_dt, accel = del_vel / accel_dt
//   baro   altitude_m = height
//   gnss   p_n = pos_ned, v_n = vel_ned; accuracies pos_error, hgt_error, spd_error
//   mag    field_ga
//   flow   gyro_rad = (bodyX, bodyY) · dt_s, flow_rad = (2 body − flow) · dt_s, dt_s the time
//          since the previous flow row (the first row only starts the intervals); gyro_rad.z
//          is NaN (not recorded); quality = qual. The set's line-of-sight rate (flow − body)
//          has the opposite sign of PX4's current convention, which the FlightLog's
//          FlowSample uses; its gyro has the IMU's sign (bodyX/Y against the IMU: slope
//          0.95/0.96, correlation 0.91/0.96). So the reader turns the line-of-sight part
//          round: flow_rad − gyro_rad = (body − flow) · dt_s. Measured in the INS replay:
//          flow innovation RMS 0.084 rad/s this way, 0.44 as logged
//          (tests/nav/test_ins_replay.cpp).
//   range  range_m = dist
// Values are as logged but for the flow's convention. Facts of this flight (measured, data README):
//   - gnss: the first non-zero position is at 202.5 s; rows before it hold zeros and
//     placeholder accuracies (pos_error 4294970 m). The horizontal accuracy is never better
//     than 5.6 m; the height swings by over 40 m while the barometer moves by less than 4 m:
//     GNSS height is unusable. refLLH looks rounded (whole degrees and metres).
//   - baro: height is positive up (it rises with the range finder in flight) but is not
//     referenced to the origin (about −58 m at the start), unlike BaroSample's convention.
//   - range: 0 marks an out-of-range reading (about 14 % of the rows).
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/io/error.hpp"

namespace uavkf::io {

struct Px4ReplayLog {
  FlightLog log;                                                  ///< source = the directory
  std::vector<std::string> streams;                               ///< the files read, e.g. "imu_data.csv"
  double ref_lat_deg = std::numeric_limits<double>::quiet_NaN();  ///< gps_data.csv's refLLH
  double ref_lon_deg = std::numeric_limits<double>::quiet_NaN();
  double ref_alt_m = std::numeric_limits<double>::quiet_NaN();
};

/// Reads the CSV files in `dir`; a missing file is a stream the log lacks. Fields are numbers in
/// strtod's forms (C locale, no spaces: a leading '+', hexadecimal), finite. Throws FormatError
/// "FILE:LINE: reason" for a wrong header or comment line, a field that is not a finite number,
/// a row of the wrong length, a line over 64 KiB, time going backwards or an IMU interval ≤ 0;
/// "FILE: reason" for a file that is not a regular one (io/input_file.hpp); and "DIR: reason"
/// when `dir` is not a directory or holds none of the files.
Px4ReplayLog read_px4_replay_csv(const std::filesystem::path& dir);

}  // namespace uavkf::io
