#pragma once
// The FlightLog on disk: a directory with one CSV file per stream (truth.csv, imu.csv,
// gnss.csv, baro.csv, mag.csv, range.csv, flow.csv, uwb_anchors.csv, uwb.csv, battery.csv,
// motors.csv) and source.txt. Each CSV starts with its header
// line of column names (docs/data_formats.md lists them with units); numbers are written with
// 17 significant digits, so a log read back is bit-identical; read in any form strtod takes
// in the C locale (a leading '+', hexadecimal "0x1.8p3"; no spaces), finite. A stream a log
// lacks has no file (nothing of its name: a dangling link is an error). `nan` marks a value the
// source lacks. Malformed input is an error naming the file, the line and the reason; each
// file must be a regular one (a link to one is fine; a FIFO or a device is refused before it
// is opened) with lines of at most 64 KiB (io/input_file.hpp).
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
