#include "uavkf/io/px4_log.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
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
std::vector<std::pair<std::size_t, double>> relative_samples(const Columns& c, std::string_view relative) {
  const std::vector<double> t_us = c.timestamp_us(), rel_us = c.get(relative);
  std::vector<std::pair<std::size_t, double>> rows;
  double last_us = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < t_us.size(); ++k)
    if (rel_us[k] != kRelativeTimestampInvalid && t_us[k] + rel_us[k] > last_us) {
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

void imu(const UlogFile& ulog, const std::string& src, Px4Log& out) {
  const UlogTopic* t = first_of(ulog, {"sensor_combined"});
  if (!t) {
    out.missing.push_back("no IMU (sensor_combined)");
    return;
  }
  const Columns c(*t, src);
  const std::vector<double> t_s = c.time_s(), gyro_dt = c.interval_s("gyro_integral_dt"),
                            accel_dt = c.interval_s("accelerometer_integral_dt");
  const std::vector<Vec<3>> gyro = c.vec3(indexed("gyro_rad")), accel = c.vec3(indexed("accelerometer_m_s2"));
  out.log.imu.reserve(c.size());
  for (std::size_t k = 0; k < c.size(); ++k)
    out.log.imu.push_back({.t_s = t_s[k],
                           .dt_s = gyro_dt[k],
                           .gyro_radps = gyro[k],
                           .accel_mps2 = accel[k],
                           .delta_angle_rad = gyro[k] * gyro_dt[k],
                           .delta_velocity_mps = accel[k] * accel_dt[k]});
  out.sources.push_back("imu: sensor_combined");
}

void mag(const UlogFile& ulog, const std::string& src, const Columns* combined, Px4Log& out) {
  const auto add = [&](const Columns& c, const Names& field) {
    const std::vector<double> t_s = c.sample_time_s(), received = c.time_s();
    const std::vector<Vec<3>> b = c.vec3(field);
    for (std::size_t k = 0; k < c.size(); ++k) out.log.mag.push_back({t_s[k], received[k], b[k]});
    out.sources.push_back("mag: " + c.name());
  };
  if (const UlogTopic* t = first_of(ulog, {"vehicle_magnetometer"})) {
    add(Columns(*t, src), indexed("magnetometer_ga"));
  } else if (const UlogTopic* raw = first_of(ulog, {"sensor_mag"})) {
    add(Columns(*raw, src), {"x", "y", "z"});
  } else if (combined) {
    const std::vector<Vec<3>> b = combined->vec3(indexed("magnetometer_ga"));
    const std::vector<double> received = combined->time_s();
    for (const auto& [k, t] : relative_samples(*combined, "magnetometer_timestamp_relative"))
      out.log.mag.push_back({t, received[k], b[k]});
    if (!out.log.mag.empty()) out.sources.push_back("mag: sensor_combined.magnetometer_ga");
  }
  if (out.log.mag.empty()) out.missing.push_back("no magnetometer");
}

void baro(const UlogFile& ulog, const std::string& src, const Columns* combined, Px4Log& out) {
  if (const UlogTopic* t = first_of(ulog, {"vehicle_air_data"})) {
    const Columns c(*t, src);
    const std::vector<double> t_s = c.sample_time_s(), received = c.time_s(), alt = c.get("baro_alt_meter");
    for (std::size_t k = 0; k < c.size(); ++k) out.log.baro.push_back({t_s[k], received[k], alt[k]});
    out.sources.push_back("baro: vehicle_air_data");
  } else if (combined) {
    const std::vector<double> alt = combined->get("baro_alt_meter"), received = combined->time_s();
    for (const auto& [k, t] : relative_samples(*combined, "baro_timestamp_relative"))
      out.log.baro.push_back({t, received[k], alt[k]});
    if (!out.log.baro.empty()) out.sources.push_back("baro: sensor_combined.baro_alt_meter");
  }
  if (out.log.baro.empty()) {
    out.missing.push_back("no barometer");
    return;
  }
  out.baro_reference_m = out.log.baro.front().altitude_m;
  for (BaroSample& s : out.log.baro) s.altitude_m -= out.baro_reference_m;
}

void gnss(const UlogFile& ulog, const std::string& src, Px4Log& out) {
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
  Vec<3> origin = Vec<3>::Zero();
  Mat<3, 3> c_ne = Mat<3, 3>::Identity();
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (fix[k] < 3.0 || vel_valid[k] == 0.0) continue;
    const double lat_deg = lat[k] * angle_unit, lon_deg = lon[k] * angle_unit;
    // Altitude above MSL stands in for the ellipsoidal height: the geoid's offset between
    // the two is constant over a flight's area, so differences from the origin keep.
    const double alt_m = alt[k] * alt_unit;
    if (out.log.gnss.empty()) {
      out.gnss_origin_lat_deg = lat_deg, out.gnss_origin_lon_deg = lon_deg;
      out.gnss_origin_alt_m = alt_m;
      origin = ecef(lat_deg, lon_deg, alt_m);
      c_ne = ned_from_ecef(lat_deg, lon_deg);
    }
    out.log.gnss.push_back({.t_s = t_s[k],
                            .t_received_s = received[k],
                            .p_n = c_ne * (ecef(lat_deg, lon_deg, alt_m) - origin),
                            .v_n = v_n[k],
                            .horizontal_accuracy_m = eph[k],
                            .vertical_accuracy_m = epv[k],
                            .speed_accuracy_mps = s_acc[k]});
  }
  if (out.log.gnss.empty()) {
    out.missing.push_back("no GNSS (" + std::to_string(c.size()) + " samples of " + c.name() +
                          ", none a 3D fix with a valid velocity)");
    return;
  }
  out.sources.push_back("gnss: " + c.name());
}

void range(const UlogFile& ulog, const std::string& src, Px4Log& out) {
  for (const UlogTopic* t : instances(ulog, "distance_sensor")) {
    const Columns c(*t, src);
    const std::vector<double> orientation =
        c.has("orientation") ? c.get("orientation") : std::vector<double>(c.size(), kDownwardFacing);
    const std::vector<double> d = c.get("current_distance"), lo = c.get("min_distance"),
                              hi = c.get("max_distance"), t_s = c.sample_time_s(), received = c.time_s();
    for (std::size_t k = 0; k < c.size(); ++k)
      if (orientation[k] == kDownwardFacing && d[k] >= lo[k] && d[k] <= hi[k])
        out.log.range.push_back({t_s[k], received[k], d[k]});
    if (!out.log.range.empty()) {
      out.sources.push_back("range: distance_sensor instance " + std::to_string(t->multi_id));
      return;
    }
  }
  out.missing.push_back("no range finder (downward distance_sensor)");
}

void flow(const UlogFile& ulog, const std::string& src, Px4Log& out) {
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
  for (std::size_t k = 0; k < c.size(); ++k)
    if (dt[k] > 0.0 && gyro_valid[k] != 0.0)
      out.log.flow.push_back({.t_s = t_s[k],
                              .t_received_s = received[k],
                              .dt_s = dt[k],
                              .flow_rad = {fx[k], fy[k]},
                              .gyro_rad = gyro[k],
                              .quality = quality[k] / 255.0});
  if (out.log.flow.empty())
    out.missing.push_back("no optical flow (" + c.name() + " has no integrated sample)");
  else
    out.sources.push_back("flow: " + c.name());
}

void estimate(const UlogFile& ulog, const std::string& src, Px4Log& out) {
  if (const UlogTopic* t = first_of(ulog, {"vehicle_attitude"})) {
    const Columns c(*t, src);
    const std::vector<double> t_s = c.time_s(), w = c.get("q[0]"), x = c.get("q[1]"), y = c.get("q[2]"),
                              z = c.get("q[3]");
    for (std::size_t k = 0; k < c.size(); ++k)
      out.estimate.attitude.push_back({t_s[k], Eigen::Quaterniond(w[k], x[k], y[k], z[k])});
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
  const auto valid = [](double ok, double x) { return ok != 0.0 ? x : NAN; };
  for (std::size_t k = 0; k < c.size(); ++k)
    out.estimate.local_position.push_back(
        {t_s[k],
         {valid(xy_ok[k], p[k].x()), valid(xy_ok[k], p[k].y()), valid(z_ok[k], p[k].z())},
         {valid(vxy_ok[k], v[k].x()), valid(vxy_ok[k], v[k].y()), valid(vz_ok[k], v[k].z())}});
}

}  // namespace

Px4Log px4_flight_log(const UlogFile& ulog, const std::string& source) {
  Px4Log out;
  out.log.source = source;
  imu(ulog, source, out);
  std::optional<Columns> combined;
  if (const UlogTopic* t = first_of(ulog, {"sensor_combined"})) combined.emplace(*t, source);
  mag(ulog, source, legacy_combined(combined, "magnetometer_ga[0]"), out);
  baro(ulog, source, legacy_combined(combined, "baro_alt_meter"), out);
  gnss(ulog, source, out);
  range(ulog, source, out);
  flow(ulog, source, out);
  estimate(ulog, source, out);
  if (const auto p = ulog.parameters.find("EKF2_MAG_DECL");
      p != ulog.parameters.end() && std::isfinite(p->second))
    out.mag_declination_deg = p->second;
  return out;
}

Px4Log read_px4_log(const std::filesystem::path& file, const UlogOptions& options) {
  return px4_flight_log(read_ulog(file, options), file.string());
}

}  // namespace uavkf::io
