#include "uavkf/io/flight_log_csv.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string_view>
#include <vector>

#include "csv_table.hpp"
#include "uavkf/io/input_file.hpp"

namespace uavkf::io {
namespace {

namespace fs = std::filesystem;

// Each stream: its file, its columns, and the conversion of one sample to and from a row.
template <class T>
struct Stream;

template <>
struct Stream<TruthSample> {
  static constexpr const char* kFile = "truth.csv";
  static constexpr std::array kColumns{
      "t_s",    "p_n_x",  "p_n_y",  "p_n_z",    "v_n_x",     "v_n_y",     "v_n_z",
      "q_nb_w", "q_nb_x", "q_nb_y", "q_nb_z",   "omega_b_x", "omega_b_y", "omega_b_z",
      "f_b_x",  "f_b_y",  "f_b_z",  "wind_n_x", "wind_n_y",  "wind_n_z",  "battery_soc"};
  static void to(const TruthSample& s, double* r) {
    r[0] = s.t_s;
    for (int i = 0; i < 3; ++i) r[1 + i] = s.p_n(i), r[4 + i] = s.v_n(i);
    r[7] = s.q_nb.w(), r[8] = s.q_nb.x(), r[9] = s.q_nb.y(), r[10] = s.q_nb.z();
    for (int i = 0; i < 3; ++i)
      r[11 + i] = s.omega_b(i), r[14 + i] = s.specific_force_b(i), r[17 + i] = s.wind_n(i);
    r[20] = s.battery_soc;
  }
  static TruthSample from(const double* r) {
    return {r[0],
            Vec<3>{r[1], r[2], r[3]},
            Vec<3>{r[4], r[5], r[6]},
            Eigen::Quaterniond(r[7], r[8], r[9], r[10]),
            Vec<3>{r[11], r[12], r[13]},
            Vec<3>{r[14], r[15], r[16]},
            Vec<3>{r[17], r[18], r[19]},
            r[20]};
  }
};

template <>
struct Stream<ImuSample> {
  static constexpr const char* kFile = "imu.csv";
  static constexpr std::array kColumns{"t_s",      "dt_s",    "gyro_x",  "gyro_y",   "gyro_z",
                                       "accel_x",  "accel_y", "accel_z", "dangle_x", "dangle_y",
                                       "dangle_z", "dvel_x",  "dvel_y",  "dvel_z"};
  static void to(const ImuSample& s, double* r) {
    r[0] = s.t_s, r[1] = s.dt_s;
    for (int i = 0; i < 3; ++i) {
      r[2 + i] = s.gyro_radps(i), r[5 + i] = s.accel_mps2(i);
      r[8 + i] = s.delta_angle_rad(i), r[11 + i] = s.delta_velocity_mps(i);
    }
  }
  static ImuSample from(const double* r) {
    return {r[0],
            r[1],
            Vec<3>{r[2], r[3], r[4]},
            Vec<3>{r[5], r[6], r[7]},
            Vec<3>{r[8], r[9], r[10]},
            Vec<3>{r[11], r[12], r[13]}};
  }
};

template <>
struct Stream<GnssSample> {
  static constexpr const char* kFile = "gnss.csv";
  static constexpr std::array kColumns{"t_s",   "t_received_s", "p_n_x",   "p_n_y",   "p_n_z",    "v_n_x",
                                       "v_n_y", "v_n_z",        "h_acc_m", "v_acc_m", "s_acc_mps"};
  static void to(const GnssSample& s, double* r) {
    r[0] = s.t_s, r[1] = s.t_received_s;
    for (int i = 0; i < 3; ++i) r[2 + i] = s.p_n(i), r[5 + i] = s.v_n(i);
    r[8] = s.horizontal_accuracy_m, r[9] = s.vertical_accuracy_m, r[10] = s.speed_accuracy_mps;
  }
  static GnssSample from(const double* r) {
    return {r[0], r[1], Vec<3>{r[2], r[3], r[4]}, Vec<3>{r[5], r[6], r[7]}, r[8], r[9], r[10]};
  }
};

template <>
struct Stream<BaroSample> {
  static constexpr const char* kFile = "baro.csv";
  static constexpr std::array kColumns{"t_s", "t_received_s", "altitude_m"};
  static void to(const BaroSample& s, double* r) { r[0] = s.t_s, r[1] = s.t_received_s, r[2] = s.altitude_m; }
  static BaroSample from(const double* r) { return {r[0], r[1], r[2]}; }
};

template <>
struct Stream<MagSample> {
  static constexpr const char* kFile = "mag.csv";
  static constexpr std::array kColumns{"t_s", "t_received_s", "field_b_x_gauss", "field_b_y_gauss",
                                       "field_b_z_gauss"};
  static void to(const MagSample& s, double* r) {
    r[0] = s.t_s, r[1] = s.t_received_s;
    for (int i = 0; i < 3; ++i) r[2 + i] = s.field_b_gauss(i);
  }
  static MagSample from(const double* r) { return {r[0], r[1], Vec<3>{r[2], r[3], r[4]}}; }
};

template <>
struct Stream<RangeSample> {
  static constexpr const char* kFile = "range.csv";
  static constexpr std::array kColumns{"t_s", "t_received_s", "range_m"};
  static void to(const RangeSample& s, double* r) { r[0] = s.t_s, r[1] = s.t_received_s, r[2] = s.range_m; }
  static RangeSample from(const double* r) { return {r[0], r[1], r[2]}; }
};

template <>
struct Stream<FlowSample> {
  static constexpr const char* kFile = "flow.csv";
  static constexpr std::array kColumns{"t_s",        "t_received_s", "dt_s",       "flow_x_rad", "flow_y_rad",
                                       "gyro_x_rad", "gyro_y_rad",   "gyro_z_rad", "quality"};
  static void to(const FlowSample& s, double* r) {
    r[0] = s.t_s, r[1] = s.t_received_s, r[2] = s.dt_s, r[3] = s.flow_rad.x(), r[4] = s.flow_rad.y();
    for (int i = 0; i < 3; ++i) r[5 + i] = s.gyro_rad(i);
    r[8] = s.quality;
  }
  static FlowSample from(const double* r) {
    return {r[0], r[1], r[2], Vec<2>{r[3], r[4]}, Vec<3>{r[5], r[6], r[7]}, r[8]};
  }
};

template <>
struct Stream<UwbAnchor> {
  static constexpr const char* kFile = "uwb_anchors.csv";
  static constexpr std::array kColumns{"id", "p_n_x", "p_n_y", "p_n_z"};
  static void to(const UwbAnchor& s, double* r) {
    r[0] = s.id;
    for (int i = 0; i < 3; ++i) r[1 + i] = s.p_n(i);
  }
  static UwbAnchor from(const double* r) { return {static_cast<int>(r[0]), Vec<3>{r[1], r[2], r[3]}}; }
};

template <>
struct Stream<UwbSample> {
  static constexpr const char* kFile = "uwb.csv";
  static constexpr std::array kColumns{"t_s", "t_received_s", "anchor", "range_m"};
  static void to(const UwbSample& s, double* r) {
    r[0] = s.t_s, r[1] = s.t_received_s, r[2] = s.anchor, r[3] = s.range_m;
  }
  static UwbSample from(const double* r) { return {r[0], r[1], static_cast<int>(r[2]), r[3]}; }
};

template <>
struct Stream<BatterySample> {
  static constexpr const char* kFile = "battery.csv";
  static constexpr std::array kColumns{"t_s", "voltage_v", "current_a"};
  static void to(const BatterySample& s, double* r) { r[0] = s.t_s, r[1] = s.voltage_v, r[2] = s.current_a; }
  static BatterySample from(const double* r) { return {r[0], r[1], r[2]}; }
};

template <>
struct Stream<MotorSample> {
  static constexpr const char* kFile = "motors.csv";
  static constexpr std::array kColumns{"t_s",     "cmd_0",   "cmd_1",   "cmd_2",  "cmd_3",
                                       "speed_0", "speed_1", "speed_2", "speed_3"};
  static void to(const MotorSample& s, double* r) {
    r[0] = s.t_s;
    for (int i = 0; i < 4; ++i) r[1 + i] = s.command_radps(i), r[5 + i] = s.speed_radps(i);
  }
  static MotorSample from(const double* r) {
    return {r[0], Vec<4>{r[1], r[2], r[3], r[4]}, Vec<4>{r[5], r[6], r[7], r[8]}};
  }
};

// Per-stream reading rules: NaN ("not available") only where a source may lack a value (the
// truth of a recorded dataset, a flow sensor's missing gyro axis); the column holding an integer id; whether
// rows are in time order (the anchors are a list, not a time series).
template <class T>
inline constexpr bool kNanAllowed = false;
template <>
inline constexpr bool kNanAllowed<TruthSample> = true;
template <>
inline constexpr bool kNanAllowed<FlowSample> = true;  // e.g. a log without the flow gyro's z
template <class T>
inline constexpr int kIntegerColumn = -1;
template <>
inline constexpr int kIntegerColumn<UwbAnchor> = 0;
template <>
inline constexpr int kIntegerColumn<UwbSample> = 2;
template <class T>
inline constexpr bool kTimeOrdered = true;
template <>
inline constexpr bool kTimeOrdered<UwbAnchor> = false;

template <class T>
std::string header() {
  std::string h;
  for (const char* c : Stream<T>::kColumns) h += (h.empty() ? "" : ",") + std::string(c);
  return h;
}

// `file_name`: another file of the stream's format (a redundant unit's imu_1.csv, written with
// its header when empty: the units are numbered by their files).
template <class T>
void write_stream(const fs::path& dir, const std::vector<T>& samples,
                  const std::string& file_name = Stream<T>::kFile) {
  const fs::path file = dir / file_name;
  if (samples.empty() && file_name == Stream<T>::kFile) {
    fs::remove(file);
    return;
  }
  std::ofstream out(file);
  if (!out) throw FormatError(file.string() + ": cannot open for writing");
  out << header<T>() << '\n';
  std::array<double, Stream<T>::kColumns.size()> row{};
  char buf[32];
  for (const T& s : samples) {
    Stream<T>::to(s, row.data());
    for (std::size_t i = 0; i < row.size(); ++i) {
      const auto r = std::to_chars(buf, buf + sizeof buf, row[i], std::chars_format::general, 17);
      if (i) out << ',';
      out.write(buf, r.ptr - buf);
    }
    out << '\n';
  }
  if (!out) throw FormatError(file.string() + ": write failed");
}

template <class T>
std::vector<T> read_stream(const fs::path& dir, const std::string& file_name = Stream<T>::kFile) {
  const fs::path file = dir / file_name;
  std::vector<T> samples;
  if (!path_exists(file)) return samples;  // the source lacks this stream
  LineReader in(file);
  const auto fail = [&](std::size_t line, const std::string& why) { in.fail(line, why); };
  std::string text;
  if (!in.next(text)) fail(1, "empty file, expected the header line");
  if (text != header<T>())
    fail(1, "header is " + quoted_excerpt(text, std::max(kEchoBytes, header<T>().size())) + ", expected '" +
                header<T>() + "'");
  constexpr std::size_t n = Stream<T>::kColumns.size();
  std::array<double, n> row{};
  double last_t = -INFINITY;
  while (in.next(text)) {
    const std::size_t line = in.line_number();
    if (text.empty()) continue;
    std::string_view rest = text;
    std::size_t col = 0;
    while (true) {
      if (col == n) fail(line, "more than " + std::to_string(n) + " columns");
      const std::size_t comma = rest.find(',');
      const bool nan_ok = kNanAllowed<T> && col > 0;
      if (!parse_strtod_form(rest.substr(0, comma), row[col]) || std::isinf(row[col]) ||
          (!nan_ok && std::isnan(row[col])))
        fail(line, std::string("column '") + Stream<T>::kColumns[col] + "' is not a number" +
                       (nan_ok ? " (finite or nan)" : " (finite)"));
      if (static_cast<int>(col) == kIntegerColumn<T> &&
          (row[col] != std::round(row[col]) || std::abs(row[col]) > 1e9))
        fail(line, std::string("column '") + Stream<T>::kColumns[col] + "' is not an integer");
      ++col;
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
    if (col != n) fail(line, std::to_string(col) + " columns, expected " + std::to_string(n));
    if (kTimeOrdered<T> && row[0] < last_t)
      fail(line, std::string(Stream<T>::kColumns[0]) + " goes backwards");
    last_t = row[0];
    samples.push_back(Stream<T>::from(row.data()));
  }
  return samples;
}

// Redundant unit u's file of a stream: imu.csv -> imu_u.csv.
template <class T>
std::string unit_file(std::size_t u) {
  const std::string base = Stream<T>::kFile;
  return base.substr(0, base.size() - 4) + "_" + std::to_string(u) + ".csv";
}

// Units 1..N-1 of a stream, and no file of a unit beyond them (left by an earlier log).
template <class T>
void write_units(const fs::path& dir, const std::vector<std::vector<T>>& units) {
  for (std::size_t u = 1; u <= units.size(); ++u) write_stream(dir, units[u - 1], unit_file<T>(u));
  for (std::size_t u = units.size() + 1; fs::exists(dir / unit_file<T>(u)); ++u)
    fs::remove(dir / unit_file<T>(u));
}

// Units 1, 2, ... up to the first missing file.
template <class T>
std::vector<std::vector<T>> read_units(const fs::path& dir) {
  std::vector<std::vector<T>> units;
  for (std::size_t u = 1; path_exists(dir / unit_file<T>(u)); ++u)
    units.push_back(read_stream<T>(dir, unit_file<T>(u)));
  return units;
}

}  // namespace

void write_flight_log(const fs::path& dir, const FlightLog& log) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw FormatError(dir.string() + ": cannot create directory (" + ec.message() + ")");
  std::ofstream(dir / "source.txt") << log.source << '\n';
  write_stream(dir, log.truth);
  write_stream(dir, log.imu);
  write_stream(dir, log.gnss);
  write_stream(dir, log.baro);
  write_stream(dir, log.mag);
  write_stream(dir, log.range);
  write_stream(dir, log.flow);
  write_stream(dir, log.uwb_anchors);
  write_stream(dir, log.uwb);
  write_stream(dir, log.battery);
  write_stream(dir, log.motors);
  write_units(dir, log.redundant_imu);
  write_units(dir, log.redundant_mag);
}

FlightLog read_flight_log(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw FormatError(dir.string() + ": not a flight-log directory");
  FlightLog log;
  if (path_exists(dir / "source.txt")) {
    LineReader src(dir / "source.txt");
    src.next(log.source);
  }
  log.truth = read_stream<TruthSample>(dir);
  log.imu = read_stream<ImuSample>(dir);
  log.gnss = read_stream<GnssSample>(dir);
  log.baro = read_stream<BaroSample>(dir);
  log.mag = read_stream<MagSample>(dir);
  log.range = read_stream<RangeSample>(dir);
  log.flow = read_stream<FlowSample>(dir);
  log.uwb_anchors = read_stream<UwbAnchor>(dir);
  log.uwb = read_stream<UwbSample>(dir);
  log.battery = read_stream<BatterySample>(dir);
  log.motors = read_stream<MotorSample>(dir);
  log.redundant_imu = read_units<ImuSample>(dir);
  log.redundant_mag = read_units<MagSample>(dir);
  if (log.redundant_mag.size() != log.redundant_imu.size())
    throw FormatError(dir.string() + ": " + std::to_string(log.redundant_imu.size()) +
                      " redundant IMU files (imu_N.csv) but " + std::to_string(log.redundant_mag.size()) +
                      " magnetometer files (mag_N.csv), expected one each per unit");
  return log;
}

}  // namespace uavkf::io
