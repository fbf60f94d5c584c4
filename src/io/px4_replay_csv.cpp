#include "uavkf/io/px4_replay_csv.hpp"

#include "csv_table.hpp"
#include "uavkf/io/input_file.hpp"

#include <cmath>
#include <limits>
#include <optional>
#include <string_view>

namespace uavkf::io {
namespace {

namespace fs = std::filesystem;

double seconds(double time_us) { return time_us * 1e-6; }

void imu(const CsvTable& t, FlightLog& log) {
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double* r = t.row(k);
    if (r[1] <= 0.0 || r[5] <= 0.0) t.fail(t.lines[k], "gyro_dt and accel_dt must be > 0");
    const Vec<3> d_angle{r[2], r[3], r[4]}, d_velocity{r[6], r[7], r[8]};
    log.imu.push_back({.t_s = seconds(r[0]),
                       .dt_s = r[1],
                       .gyro_radps = d_angle / r[1],
                       .accel_mps2 = d_velocity / r[5],
                       .delta_angle_rad = d_angle,
                       .delta_velocity_mps = d_velocity});
  }
}

void gnss(const CsvTable& t, Px4ReplayLog& out) {
  // The comment line: "# start_index=1604; refLLH=[-38, 145, 30]".
  const std::size_t at = t.comment.find("refLLH=[");
  const std::size_t close = t.comment.find(']', at);
  if (at == std::string::npos || close == std::string::npos)
    t.fail(1, "the comment line has no refLLH=[lat, lon, h]");
  const std::string_view llh = std::string_view(t.comment).substr(at + 8, close - at - 8);
  const std::vector<std::string_view> parts = split_csv_fields(llh);
  double* ref[3] = {&out.ref_lat_deg, &out.ref_lon_deg, &out.ref_alt_m};
  if (parts.size() != 3) t.fail(1, "refLLH needs three numbers");
  for (std::size_t i = 0; i < 3; ++i) {
    std::string_view p = parts[i];
    while (p.starts_with(' ')) p.remove_prefix(1);
    if (!parse_csv_number(p, *ref[i])) t.fail(1, "refLLH: " + quoted_excerpt(parts[i]) + " is not a number");
  }
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double* r = t.row(k);
    out.log.gnss.push_back({.t_s = seconds(r[0]),
                            .t_received_s = seconds(r[0]),
                            .p_n = {r[4], r[5], r[6]},
                            .v_n = {r[7], r[8], r[9]},
                            .horizontal_accuracy_m = r[1],
                            .vertical_accuracy_m = r[3],
                            .speed_accuracy_mps = r[2]});
  }
}

void flow(const CsvTable& t, FlightLog& log) {
  for (std::size_t k = 1; k < t.size(); ++k) {
    const double* r = t.row(k);
    const double dt = seconds(r[0] - t.row(k - 1)[0]);
    log.flow.push_back({.t_s = seconds(r[0]),
                        .t_received_s = seconds(r[0]),
                        .dt_s = dt,
                        .flow_rad = (2.0 * Vec<2>{r[4], r[5]} - Vec<2>{r[2], r[3]}) * dt,  // see the header
                        .gyro_rad = {r[4] * dt, r[5] * dt, NAN},
                        .quality = r[1]});
  }
}

}  // namespace

Px4ReplayLog read_px4_replay_csv(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw FormatError(dir.string() + ": not a directory");
  Px4ReplayLog out;
  FlightLog& log = out.log;
  log.source = dir.string();
  const auto table = [&](const char* name, std::string_view header, bool with_comment = false) {
    const fs::path file = dir / name;
    if (!path_exists(file)) return std::optional<CsvTable>();
    out.streams.push_back(name);
    return std::optional<CsvTable>(
        read_csv_table(file, header, {.comment_line = with_comment, .increasing_first_column = true}));
  };
  if (const auto t = table("imu_data.csv",
                           "time_us,gyro_dt,del_ang_0,del_ang_1,del_ang_2,accel_dt,del_vel_0,"
                           "del_vel_1,del_vel_2"))
    imu(*t, log);
  if (const auto t = table("baro_data.csv", "time_us,height"))
    for (std::size_t k = 0; k < t->size(); ++k)
      log.baro.push_back({seconds(t->row(k)[0]), seconds(t->row(k)[0]), t->row(k)[1]});
  if (const auto t = table("gps_data.csv",
                           "time_us,pos_error,spd_error,hgt_error,pos_ned_0,pos_ned_1,pos_ned_2,"
                           "vel_ned_0,vel_ned_1,vel_ned_2",
                           true))
    gnss(*t, out);
  if (const auto t = table("mag_data.csv", "time_us,field_ga_0,field_ga_1,field_ga_2"))
    for (std::size_t k = 0; k < t->size(); ++k) {
      const double* r = t->row(k);
      log.mag.push_back({seconds(r[0]), seconds(r[0]), Vec<3>{r[1], r[2], r[3]}});
    }
  if (const auto t = table("flow_data.csv", "time_us,qual,flowX,flowY,bodyX,bodyY")) flow(*t, log);
  if (const auto t = table("rng_data.csv", "time_us,dist"))
    for (std::size_t k = 0; k < t->size(); ++k)
      log.range.push_back({seconds(t->row(k)[0]), seconds(t->row(k)[0]), t->row(k)[1]});
  if (out.streams.empty())
    throw FormatError(dir.string() +
                      ": none of the PX4 replay files (imu_data.csv, "
                      "baro_data.csv, gps_data.csv, mag_data.csv, "
                      "flow_data.csv, rng_data.csv)");
  return out;
}

}  // namespace uavkf::io
