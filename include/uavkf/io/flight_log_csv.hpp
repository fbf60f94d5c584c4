#pragma once
// The FlightLog on disk: a directory with one CSV file per stream (truth.csv, imu.csv,
// gnss.csv, baro.csv, mag.csv, range.csv, flow.csv, uwb_anchors.csv, uwb.csv, battery.csv,
// motors.csv) and source.txt. Each CSV starts with its header
// line of column names (docs/data_formats.md lists them with units); numbers are written with
// 17 significant digits, so a log read back is bit-identical. A stream a log lacks has no
// file. `nan` marks a value the source lacks. Malformed input is an error naming the file, the
// line and the reason.
#include <filesystem>
#include <stdexcept>
#include <string>

#include "uavkf/data/flight_log.hpp"
#include "uavkf/io/error.hpp"

namespace uavkf::io {

/// Writes `log` into `dir` (created if missing; existing stream files are replaced).
void write_flight_log(const std::filesystem::path& dir, const FlightLog& log);

/// Reads a directory written by write_flight_log (or by a real-data converter).
FlightLog read_flight_log(const std::filesystem::path& dir);

}  // namespace uavkf::io
