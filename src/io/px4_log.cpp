#include "uavkf/io/px4_log.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <string_view>

namespace uavkf::io {
namespace {

constexpr double kRelativeTimestampInvalid = 2147483647.0;  // PX4's RELATIVE_TIMESTAMP_INVALID
constexpr double kDownwardFacing = 25.0;                    // distance_sensor.ROTATION_DOWNWARD_FACING
constexpr double kWgs84A = 6378137.0;                       // m, semi-major axis (NIMA TR8350.2)
constexpr double kWgs84F = 1.0 / 298.257223563;
constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);  // first eccentricity squared
// A hostile or corrupt log, screened so the replay gets time-ordered, finite streams:
// a sample stamped more than this outside the IMU's time span is a corrupt stamp (dropped), not
// an hour-long gap (the IMU runs at 100 Hz or more from boot to the end of the log)
constexpr double kTimeMargin_s = 3600.0;
// |altitude| beyond this is not an altitude (PX4 writes 3e38 for "unset"; the Dead Sea is at
// −430 m and a stratospheric balloon at 40 km)
constexpr double kMaxAltitude_m = 1e5;
constexpr double kMaxDeclination_deg = 180.0;  // EKF2_MAG_DECL is in degrees

// The samples a stream lost to screening, by reason; reported in Px4Log::warnings.
struct Screened {
  std::size_t non_finite = 0, implausible = 0, out_of_span = 0, reordered = 0;
};

// The IMU's time span, which bounds the other streams' timestamps; none without an IMU.
struct Span {
  bool known = false;
  double first_s = 0.0, last_s = 0.0;
  bool outside(double t_s) const {
    return known && (t_s < first_s - kTimeMargin_s || t_s > last_s + kTimeMargin_s);
  }
};

bool finite(std::initializer_list<double> xs) {
  return std::all_of(xs.begin(), xs.end(), [](double x) { return std::isfinite(x); });
}

// Every stream handed over is sorted by t_s. A sample stamped outside the IMU's span (±1 h) is
// dropped; one stamped before an earlier sample stays and the stream is stable-sorted (a
// single future stamp must not make every later sample look late, as dropping would; equal
// stamps, which PX4 logs do have, keep their order).
template <class S>
void order(std::vector<S>& v, const Span& span, Screened& screened) {
  const std::size_t before = v.size();
  std::erase_if(v, [&](const S& s) {
    if constexpr (requires { s.t_received_s; })
      if (span.outside(s.t_received_s)) return true;
    return span.outside(s.t_s);
  });
  screened.out_of_span += before - v.size();
  double latest = -std::numeric_limits<double>::infinity();
  for (const S& s : v)
    if (s.t_s < latest)
      ++screened.reordered;
    else
      latest = s.t_s;
  if (screened.reordered > 0)
    std::stable_sort(v.begin(), v.end(), [](const S& a, const S& b) { return a.t_s < b.t_s; });
}

void report(Px4Log& out, const std::string& stream, const Screened& s, const char* implausible = "") {
  const auto add = [&](std::size_t n, const std::string& what) {
    if (n > 0) out.warnings.push_back(stream + ": " + std::to_string(n) + " samples " + what);
  };
  add(s.non_finite, "dropped (non-finite values)");
  add(s.implausible, std::string("dropped (") + implausible + ")");
  add(s.out_of_span, "dropped (timestamp more than 1 h outside the IMU's time span)");
  add(s.reordered, "out of time order (stable-sorted by time)");
}

using Names = std::array<std::string, 3>;

Names indexed(const std::string& array) { return {array + "[0]", array + "[1]", array + "[2]"}; }

// One topic instance's columns; a missing one is an error naming the log.
class Columns {
 public:
  Columns(const UlogTopic& topic, const std::string& source) : t_(topic), source_(source) {}

  const std::string& name() const { return t_.name; }
  std::size_t size() const { return t_.size(); }
  bool has(std::string_view column) const { return t_.find(column) != nullptr; }

  std::vector<double> get(std::string_view column) const {
    if (!has(column))
      throw FormatError(source_ + ": topic " + t_.name + " has no column " + std::string(column));
    return t_.column(column);
  }

  std::vector<Vec<3>> vec3(const Names& names) const {
    const std::vector<double> x = get(names[0]), y = get(names[1]), z = get(names[2]);
    std::vector<Vec<3>> v(x.size());
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = {x[k], y[k], z[k]};
    return v;
  }

  // An interval in s from PX4's uint32 µs, or from the float s of older messages.
  std::vector<double> interval_s(std::string_view column) const {
    std::vector<double> v = get(column);
    if (t_.find(column)->type != UlogType::Float)
      for (double& x : v) x *= 1e-6;
    return v;
  }

  std::vector<double> timestamp_us() const { return t_.timestamp_us(); }

  std::vector<double> time_s() const {
    std::vector<double> t = timestamp_us();
    for (double& x : t) x *= 1e-6;
    return t;
  }

  // timestamp_sample where logged and set (SITL leaves some at 0), else timestamp.
  std::vector<double> sample_time_s() const {
    std::vector<double> t = time_s();
    if (!has("timestamp_sample")) return t;
    const std::vector<double> sample = get("timestamp_sample");
    for (std::size_t k = 0; k < t.size(); ++k)
      if (sample[k] > 0.0) t[k] = sample[k] * 1e-6;
    return t;
  }

 private:
  const UlogTopic& t_;
  const std::string& source_;
};

// The instances of `name` that have data, lowest multi_id first.
std::vector<const UlogTopic*> instances(const UlogFile& ulog, std::string_view name) {
  std::vector<const UlogTopic*> found;
  for (const UlogTopic& t : ulog.topics)
    if (t.name == name && t.size() > 0) found.push_back(&t);
  std::sort(found.begin(), found.end(),
            [](const UlogTopic* a, const UlogTopic* b) { return a->multi_id < b->multi_id; });
  return found;
}

const UlogTopic* first_of(const UlogFile& ulog, std::initializer_list<std::string_view> names) {
  for (const std::string_view name : names)
    if (const auto found = instances(ulog, name); !found.empty()) return found.front();
  return nullptr;
}

// Older sensor_combined rows repeat the latest magnetometer and barometer samples with their
// time relative to the row's: the rows where a new sample appears, and its time in s. Summed
// in µs, where the doubles are exact integers.
// A time outside the IMU's span is skipped (a corrupt relative time must not hide the samples
// after it).
std::vector<std::pair<std::size_t, double>> relative_samples(const Columns& c, std::string_view relative,
                                                             const Span& span, Screened& screened) {
  const std::vector<double> t_us = c.timestamp_us(), rel_us = c.get(relative);
  std::vector<std::pair<std::size_t, double>> rows;
  double last_us = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < t_us.size(); ++k)
    if (rel_us[k] != kRelativeTimestampInvalid && t_us[k] + rel_us[k] > last_us) {
      if (span.outside((t_us[k] + rel_us[k]) * 1e-6)) {
        ++screened.out_of_span;
        continue;
      }
      last_us = t_us[k] + rel_us[k];
      rows.emplace_back(k, last_us * 1e-6);
    }
  return rows;
}

const Columns* legacy_combined(const std::optional<Columns>& combined, const char* value) {
  return combined && combined->has(value) ? &*combined : nullptr;
}

Vec<3> ecef(double lat_deg, double lon_deg, double h_m) {
  const double lat = lat_deg * std::numbers::pi / 180.0, lon = lon_deg * std::numbers::pi / 180.0;
  const double n = kWgs84A / std::sqrt(1.0 - kWgs84E2 * std::sin(lat) * std::sin(lat));
  return {(n + h_m) * std::cos(lat) * std::cos(lon), (n + h_m) * std::cos(lat) * std::sin(lon),
          (n * (1.0 - kWgs84E2) + h_m) * std::sin(lat)};
}

// ECEF → NED at a geodetic origin (the rotation C_e^n of the origin's local tangent plane).
Mat<3, 3> ned_from_ecef(double lat_deg, double lon_deg) {
  const double lat = lat_deg * std::numbers::pi / 180.0, lon = lon_deg * std::numbers::pi / 180.0;
  const double sl = std::sin(lat), cl = std::cos(lat), so = std::sin(lon), co = std::cos(lon);
  Mat<3, 3> c;
  c << -sl * co, -sl * so, cl,  //
      -so, co, 0.0,             //
      -cl * co, -cl * so, -sl;
  return c;
}

// The IMU is the time reference: its span bounds the other streams. A sample stamped more
// than 1 h from both its neighbours (in the file's order) is a corrupt stamp and dropped.
Span imu(const UlogFile& ulog, const std::string& src, Px4Log& out) {
  const UlogTopic* t = first_of(ulog, {"sensor_combined"});
  if (!t) {
    out.missing.push_back("no IMU (sensor_combined)");
    return {};
  }
  const Columns c(*t, src);
  const std::vector<double> t_s = c.time_s(), gyro_dt = c.interval_s("gyro_integral_dt"),
                            accel_dt = c.interval_s("accelerometer_integral_dt");
  const std::vector<Vec<3>> gyro = c.vec3(indexed("gyro_rad")), accel = c.vec3(indexed("accelerometer_m_s2"));
  Screened screened;
  std::vector<ImuSample>& imu = out.log.imu;
  imu.reserve(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (!finite({t_s[k], gyro_dt[k], accel_dt[k]}) || !gyro[k].allFinite() || !accel[k].allFinite()) {
      ++screened.non_finite;
      continue;
    }
    if (gyro_dt[k] < 0.0 || accel_dt[k] < 0.0) {
      ++screened.implausible;
      continue;
    }
    imu.push_back({.t_s = t_s[k],
                   .dt_s = gyro_dt[k],
                   .gyro_radps = gyro[k],
                   .accel_mps2 = accel[k],
                   .delta_angle_rad = gyro[k] * gyro_dt[k],
                   .delta_velocity_mps = accel[k] * accel_dt[k]});
  }
  const auto far = [](double a, double b) { return std::abs(a - b) > kTimeMargin_s; };
  std::vector<bool> isolated(imu.size(), false);
  for (std::size_t k = 0; k < imu.size(); ++k)
    isolated[k] = imu.size() > 1 && (k == 0 || far(imu[k].t_s, imu[k - 1].t_s)) &&
                  (k + 1 == imu.size() || far(imu[k].t_s, imu[k + 1].t_s));
  std::size_t kept = 0;
  for (std::size_t k = 0; k < imu.size(); ++k)
    if (!isolated[k]) imu[kept++] = imu[k];
  const std::size_t dropped_isolated = imu.size() - kept;
  imu.resize(kept);
  order(imu, Span{}, screened);
  report(out, "imu", screened, "negative integration time");
  if (dropped_isolated > 0)
    out.warnings.push_back("imu: " + std::to_string(dropped_isolated) +
                           " samples dropped (timestamp more than 1 h from both neighbours)");
  if (imu.empty()) {
    out.missing.push_back("no IMU (every sensor_combined sample screened out)");
    return {};
  }
  out.sources.push_back("imu: sensor_combined");
  return {.known = true, .first_s = imu.front().t_s, .last_s = imu.back().t_s};
}

void mag(const UlogFile& ulog, const std::string& src, const Columns* combined, const Span& span,
         Px4Log& out) {
  Screened screened;
  const auto push = [&](double t_s, double received_s, const Vec<3>& b) {
    if (finite({t_s, received_s}) && b.allFinite())
      out.log.mag.push_back({t_s, received_s, b});
    else
      ++screened.non_finite;
  };
  const auto add = [&](const Columns& c, const Names& field) {
    const std::vector<double> t_s = c.sample_time_s(), received = c.time_s();
    const std::vector<Vec<3>> b = c.vec3(field);
    for (std::size_t k = 0; k < c.size(); ++k) push(t_s[k], received[k], b[k]);
    out.sources.push_back("mag: " + c.name());
  };
  if (const UlogTopic* t = first_of(ulog, {"vehicle_magnetometer"})) {
    add(Columns(*t, src), indexed("magnetometer_ga"));
  } else if (const UlogTopic* raw = first_of(ulog, {"sensor_mag"})) {
    add(Columns(*raw, src), {"x", "y", "z"});
  } else if (combined) {
    const std::vector<Vec<3>> b = combined->vec3(indexed("magnetometer_ga"));
    const std::vector<double> received = combined->time_s();
    for (const auto& [k, t] : relative_samples(*combined, "magnetometer_timestamp_relative", span, screened))
      push(t, received[k], b[k]);
    if (!out.log.mag.empty()) out.sources.push_back("mag: sensor_combined.magnetometer_ga");
  }
  order(out.log.mag, span, screened);
  report(out, "mag", screened);
  if (out.log.mag.empty()) out.missing.push_back("no magnetometer");
}

// The height reference is the first sample in time once non-finite and implausible altitudes
// are dropped (PX4 may log 3e38).
void baro(const UlogFile& ulog, const std::string& src, const Columns* combined, const Span& span,
          Px4Log& out) {
  Screened screened;
  const auto push = [&](double t_s, double received_s, double alt_m) {
    if (!finite({t_s, received_s, alt_m}))
      ++screened.non_finite;
    else if (std::abs(alt_m) >= kMaxAltitude_m)
      ++screened.implausible;
    else
      out.log.baro.push_back({t_s, received_s, alt_m});
  };
  if (const UlogTopic* t = first_of(ulog, {"vehicle_air_data"})) {
    const Columns c(*t, src);
    const std::vector<double> t_s = c.sample_time_s(), received = c.time_s(), alt = c.get("baro_alt_meter");
    for (std::size_t k = 0; k < c.size(); ++k) push(t_s[k], received[k], alt[k]);
    out.sources.push_back("baro: vehicle_air_data");
  } else if (combined) {
    const std::vector<double> alt = combined->get("baro_alt_meter"), received = combined->time_s();
    for (const auto& [k, t] : relative_samples(*combined, "baro_timestamp_relative", span, screened))
      push(t, received[k], alt[k]);
    if (!out.log.baro.empty()) out.sources.push_back("baro: sensor_combined.baro_alt_meter");
  }
  order(out.log.baro, span, screened);
  report(out, "baro", screened, "|altitude| of 1e5 m or more");
  if (out.log.baro.empty()) {
    out.missing.push_back("no barometer");
    return;
  }
  out.baro_reference_m = out.log.baro.front().altitude_m;
  for (BaroSample& s : out.log.baro) s.altitude_m -= out.baro_reference_m;
}

void gnss(const UlogFile& ulog, const std::string& src, const Span& span, Px4Log& out) {
  const UlogTopic* t = first_of(ulog, {"vehicle_gps_position", "sensor_gps"});
  if (!t) {
    out.missing.push_back("no GNSS");
    return;
  }
  const Columns c(*t, src);
  const bool degrees = c.has("latitude_deg");  // else int32 1e-7 deg and mm
  const double angle_unit = degrees ? 1.0 : 1e-7, alt_unit = degrees ? 1.0 : 1e-3;
  const std::vector<double> lat = c.get(degrees ? "latitude_deg" : "lat"),
                            lon = c.get(degrees ? "longitude_deg" : "lon"),
                            alt = c.get(degrees ? "altitude_msl_m" : "alt"), fix = c.get("fix_type"),
                            eph = c.get("eph"), epv = c.get("epv"), s_acc = c.get("s_variance_m_s"),
                            t_s = c.sample_time_s(), received = c.time_s();
  const std::vector<double> vel_valid =
      c.has("vel_ned_valid") ? c.get("vel_ned_valid") : std::vector<double>(c.size(), 1.0);
  const std::vector<Vec<3>> v_n = c.vec3({"vel_n_m_s", "vel_e_m_s", "vel_d_m_s"});
  // The kept fixes, screened and ordered in time before the first becomes the origin.
  struct Fix {
    double t_s, t_received_s, lat_deg, lon_deg, alt_m;
    std::size_t row;
  };
  std::vector<Fix> fixes;
  Screened screened;
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (fix[k] < 3.0 || vel_valid[k] == 0.0) continue;
    const double lat_deg = lat[k] * angle_unit, lon_deg = lon[k] * angle_unit;
    // Altitude above MSL stands in for the ellipsoidal height: the geoid's offset between
    // the two is constant over a flight's area, so differences from the origin keep.
    const double alt_m = alt[k] * alt_unit;
    if (!finite({t_s[k], received[k], lat_deg, lon_deg, alt_m, eph[k], epv[k], s_acc[k]}) ||
        !v_n[k].allFinite())
      ++screened.non_finite;
    else if (std::abs(lat_deg) > 90.0 || std::abs(lon_deg) > 180.0 || std::abs(alt_m) >= kMaxAltitude_m)
      ++screened.implausible;
    else
      fixes.push_back({t_s[k], received[k], lat_deg, lon_deg, alt_m, k});
  }
  order(fixes, span, screened);
  report(out, "gnss", screened,
         "latitude beyond ±90°, longitude beyond ±180° or |altitude| of 1e5 m or more");
  Vec<3> origin = Vec<3>::Zero();
  Mat<3, 3> c_ne = Mat<3, 3>::Identity();
  for (const Fix& f : fixes) {
    if (out.log.gnss.empty()) {
      out.gnss_origin_lat_deg = f.lat_deg, out.gnss_origin_lon_deg = f.lon_deg;
      out.gnss_origin_alt_m = f.alt_m;
      origin = ecef(f.lat_deg, f.lon_deg, f.alt_m);
      c_ne = ned_from_ecef(f.lat_deg, f.lon_deg);
    }
    out.log.gnss.push_back({.t_s = f.t_s,
                            .t_received_s = f.t_received_s,
                            .p_n = c_ne * (ecef(f.lat_deg, f.lon_deg, f.alt_m) - origin),
                            .v_n = v_n[f.row],
                            .horizontal_accuracy_m = eph[f.row],
                            .vertical_accuracy_m = epv[f.row],
                            .speed_accuracy_mps = s_acc[f.row]});
  }
  if (out.log.gnss.empty()) {
    out.missing.push_back("no GNSS (" + std::to_string(c.size()) + " samples of " + c.name() +
                          ", none a 3D fix with a valid velocity)");
    return;
  }
  out.sources.push_back("gnss: " + c.name());
}

void range(const UlogFile& ulog, const std::string& src, const Span& span, Px4Log& out) {
  for (const UlogTopic* t : instances(ulog, "distance_sensor")) {
    const Columns c(*t, src);
    const std::vector<double> orientation =
        c.has("orientation") ? c.get("orientation") : std::vector<double>(c.size(), kDownwardFacing);
    const std::vector<double> d = c.get("current_distance"), lo = c.get("min_distance"),
                              hi = c.get("max_distance"), t_s = c.sample_time_s(), received = c.time_s();
    Screened screened;
    for (std::size_t k = 0; k < c.size(); ++k) {
      if (orientation[k] != kDownwardFacing) continue;
      if (!finite({t_s[k], received[k], d[k]}))
        ++screened.non_finite;
      else if (d[k] >= lo[k] && d[k] <= hi[k])  // a NaN limit: none in range
        out.log.range.push_back({t_s[k], received[k], d[k]});
    }
    order(out.log.range, span, screened);
    report(out, "range", screened);
    if (!out.log.range.empty()) {
      out.sources.push_back("range: distance_sensor instance " + std::to_string(t->multi_id));
      return;
    }
  }
  out.missing.push_back("no range finder (downward distance_sensor)");
}

void flow(const UlogFile& ulog, const std::string& src, const Span& span, Px4Log& out) {
  const UlogTopic* t = first_of(ulog, {"sensor_optical_flow", "optical_flow"});
  if (!t) {
    out.missing.push_back("no optical flow");
    return;
  }
  const Columns c(*t, src);
  const bool current = c.name() == "sensor_optical_flow";
  const std::vector<double> fx = c.get(current ? "pixel_flow[0]" : "pixel_flow_x_integral"),
                            fy = c.get(current ? "pixel_flow[1]" : "pixel_flow_y_integral"),
                            dt = c.interval_s(current ? "integration_timespan_us" : "integration_timespan"),
                            quality = c.get("quality"), t_s = c.sample_time_s(), received = c.time_s();
  const std::vector<Vec<3>> gyro =
      c.vec3(current ? indexed("delta_angle")
                     : Names{"gyro_x_rate_integral", "gyro_y_rate_integral", "gyro_z_rate_integral"});
  const std::vector<double> gyro_valid =
      c.has("delta_angle_available") ? c.get("delta_angle_available") : std::vector<double>(c.size(), 1.0);
  Screened screened;
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (gyro_valid[k] == 0.0) continue;
    if (!finite({t_s[k], received[k], dt[k], fx[k], fy[k], quality[k]}) || !gyro[k].allFinite())
      ++screened.non_finite;
    else if (dt[k] > 0.0)
      out.log.flow.push_back({.t_s = t_s[k],
                              .t_received_s = received[k],
                              .dt_s = dt[k],
                              .flow_rad = {fx[k], fy[k]},
                              .gyro_rad = gyro[k],
                              .quality = quality[k] / 255.0});
  }
  order(out.log.flow, span, screened);
  report(out, "flow", screened);
  if (out.log.flow.empty())
    out.missing.push_back("no optical flow (" + c.name() + " has no integrated sample)");
  else
    out.sources.push_back("flow: " + c.name());
}

// PX4's estimate, ordered in time like the streams; a non-finite attitude is dropped, a
// non-finite position or velocity stays NaN (PX4's "not valid").
void estimate(const UlogFile& ulog, const std::string& src, const Span& span, Px4Log& out) {
  if (const UlogTopic* t = first_of(ulog, {"vehicle_attitude"})) {
    const Columns c(*t, src);
    const std::vector<double> t_s = c.time_s(), w = c.get("q[0]"), x = c.get("q[1]"), y = c.get("q[2]"),
                              z = c.get("q[3]");
    Screened screened;
    for (std::size_t k = 0; k < c.size(); ++k)
      if (finite({t_s[k], w[k], x[k], y[k], z[k]}))
        out.estimate.attitude.push_back({t_s[k], Eigen::Quaterniond(w[k], x[k], y[k], z[k])});
      else
        ++screened.non_finite;
    order(out.estimate.attitude, span, screened);
    report(out, "PX4 attitude", screened);
  } else {
    out.missing.push_back("no PX4 attitude estimate (vehicle_attitude)");
  }
  const UlogTopic* t = first_of(ulog, {"vehicle_local_position"});
  if (!t) {
    out.missing.push_back("no PX4 position estimate (vehicle_local_position)");
    return;
  }
  const Columns c(*t, src);
  const auto flag = [&](const char* name) {
    return c.has(name) ? c.get(name) : std::vector<double>(c.size(), 1.0);
  };
  const std::vector<double> t_s = c.time_s(), xy_ok = flag("xy_valid"), z_ok = flag("z_valid"),
                            vxy_ok = flag("v_xy_valid"), vz_ok = flag("v_z_valid");
  const std::vector<Vec<3>> p = c.vec3({"x", "y", "z"}), v = c.vec3({"vx", "vy", "vz"});
  const auto valid = [](double ok, double x) { return ok != 0.0 && std::isfinite(x) ? x : NAN; };
  Screened screened;
  for (std::size_t k = 0; k < c.size(); ++k)
    if (std::isfinite(t_s[k]))
      out.estimate.local_position.push_back(
          {t_s[k],
           {valid(xy_ok[k], p[k].x()), valid(xy_ok[k], p[k].y()), valid(z_ok[k], p[k].z())},
           {valid(vxy_ok[k], v[k].x()), valid(vxy_ok[k], v[k].y()), valid(vz_ok[k], v[k].z())}});
    else
      ++screened.non_finite;
  order(out.estimate.local_position, span, screened);
  report(out, "PX4 local position", screened);
}

}  // namespace

Px4Log px4_flight_log(const UlogFile& ulog, const std::string& source) {
  Px4Log out;
  out.log.source = source;
  const Span span = imu(ulog, source, out);
  std::optional<Columns> combined;
  if (const UlogTopic* t = first_of(ulog, {"sensor_combined"})) combined.emplace(*t, source);
  mag(ulog, source, legacy_combined(combined, "magnetometer_ga[0]"), span, out);
  baro(ulog, source, legacy_combined(combined, "baro_alt_meter"), span, out);
  gnss(ulog, source, span, out);
  range(ulog, source, span, out);
  flow(ulog, source, span, out);
  estimate(ulog, source, span, out);
  if (const auto p = ulog.parameters.find("EKF2_MAG_DECL"); p != ulog.parameters.end()) {
    if (std::isfinite(p->second) && std::abs(p->second) <= kMaxDeclination_deg)
      out.mag_declination_deg = p->second;
    else
      out.warnings.push_back("EKF2_MAG_DECL = " + std::to_string(p->second) +
                             " is not a declination in [-180, 180] deg: treated as absent");
  }
  return out;
}

Px4Log read_px4_log(const std::filesystem::path& file, const UlogOptions& options) {
  return px4_flight_log(read_ulog(file, options), file.string());
}

}  // namespace uavkf::io
