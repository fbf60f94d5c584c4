// The PX4 replay CSV reader: the real flight of ../shared/data/px4_replay_optical_flow reads
// with the rates, units and quirks its README documents (when present); broken copies written
// here fail with FormatError naming the file and line.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "uavkf/io/px4_replay_csv.hpp"

namespace uavkf::io {
namespace test_px4_replay_csv {

namespace fs = std::filesystem;

const fs::path kData = UAVKF_PX4_REPLAY_DIR;

#define SKIP_WITHOUT_DATA()                                                \
  do {                                                                     \
    if (!fs::is_directory(kData))                                          \
      GTEST_SKIP() << kData                                                \
                   << " not found (PX4 ecl's EKF replay sample data, see " \
                      "../shared/data/README.md)";                         \
  } while (false)

template <class S>
double rate_hz(const std::vector<S>& s) {
  return (static_cast<double>(s.size()) - 1.0) / (s.back().t_s - s.front().t_s);
}

template <class S>
bool time_ordered(const std::vector<S>& s) {
  return std::is_sorted(s.begin(), s.end(), [](const S& a, const S& b) { return a.t_s < b.t_s; });
}

TEST(Px4ReplayCsv, RealFlightStreamsRatesAndUnits) {
  SKIP_WITHOUT_DATA();
  const Px4ReplayLog r = read_px4_replay_csv(kData);
  const FlightLog& log = r.log;
  EXPECT_EQ(r.streams.size(), 6u);
  EXPECT_EQ(r.ref_lat_deg, -38.0);
  EXPECT_EQ(r.ref_lon_deg, 145.0);
  EXPECT_EQ(r.ref_alt_m, 30.0);

  ASSERT_EQ(log.imu.size(), 81518u);
  EXPECT_NEAR(rate_hz(log.imu), 250.0, 1.0);
  EXPECT_NEAR(log.imu.back().t_s - log.imu.front().t_s, 326.6, 0.1);
  double accel = 0.0;
  for (std::size_t k = 0; k < 2500; ++k) accel += log.imu[k].accel_mps2.norm() / 2500;
  EXPECT_NEAR(accel, 9.6, 0.3);  // on the ground before take-off at ~47 s
  const ImuSample& s = log.imu[100];
  EXPECT_NEAR(s.dt_s, 0.004, 1e-3);
  EXPECT_LT((s.gyro_radps * s.dt_s - s.delta_angle_rad).norm(), 1e-15);

  EXPECT_EQ(log.baro.size(), 21928u);
  EXPECT_NEAR(rate_hz(log.baro), 67.0, 1.0);
  EXPECT_NEAR(log.baro.front().altitude_m, -58.5, 0.1);  // as logged: not from the origin

  ASSERT_EQ(log.gnss.size(), 1634u);
  EXPECT_NEAR(rate_hz(log.gnss), 5.0, 0.05);
  const auto fix =
      std::find_if(log.gnss.begin(), log.gnss.end(), [](const GnssSample& g) { return !g.p_n.isZero(0.0); });
  ASSERT_NE(fix, log.gnss.end());
  EXPECT_NEAR(fix->t_s, 202.5, 0.1);
  EXPECT_EQ(log.gnss.front().horizontal_accuracy_m, 4294970.0);  // placeholder before a fix
  double best = INFINITY;
  for (auto g = fix; g != log.gnss.end(); ++g) best = std::min(best, g->horizontal_accuracy_m);
  EXPECT_NEAR(best, 5.646, 1e-9);

  EXPECT_EQ(log.mag.size(), 14790u);
  EXPECT_NEAR(rate_hz(log.mag), 45.3, 0.5);
  EXPECT_NEAR(log.mag[0].field_b_gauss.norm(), 0.65, 0.1);

  ASSERT_EQ(log.flow.size(), 2618u);  // the first row only starts the intervals
  EXPECT_NEAR(rate_hz(log.flow), 9.6, 0.1);
  EXPECT_NEAR(log.flow[0].dt_s, 0.104636, 1e-9);
  // The line-of-sight part turned round into PX4's current convention (the reader's header).
  EXPECT_NEAR(log.flow[0].flow_rad.x(), (2.0 * -0.2286872196 - 0.5239542626) * 0.104636, 1e-12);
  EXPECT_TRUE(std::isnan(log.flow[0].gyro_rad.z()));
  EXPECT_NEAR(log.flow[0].quality, 0.5215686275, 1e-12);

  ASSERT_EQ(log.range.size(), 6178u);
  EXPECT_NEAR(rate_hz(log.range), 18.9, 0.2);
  const auto zeros = std::count_if(log.range.begin(), log.range.end(),
                                   [](const RangeSample& x) { return x.range_m == 0.0; });
  EXPECT_EQ(zeros, 836);  // out-of-range readings, as logged

  EXPECT_TRUE(time_ordered(log.imu) && time_ordered(log.baro) && time_ordered(log.gnss) &&
              time_ordered(log.mag) && time_ordered(log.flow) && time_ordered(log.range));
}

// Per process, so concurrent test runs do not share a directory.
fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void expect_error(const fs::path& dir, const std::string& what) {
  try {
    read_px4_replay_csv(dir);
    ADD_FAILURE() << "no error; expected '" << what << "'";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Px4ReplayCsv, MalformedFilesNameTheFileAndLine) {
  const fs::path dir = fresh_dir("px4_replay");
  expect_error(dir, "none of the PX4 replay files");
  expect_error(dir / "missing", "missing: not a directory");
  const auto put = [&](const char* name, const std::string& text) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / name) << text;
  };
  put("baro_data.csv", "time_us,height\n1,2\n3,4\n");
  const Px4ReplayLog ok = read_px4_replay_csv(dir);
  EXPECT_EQ(ok.streams, std::vector<std::string>{"baro_data.csv"});
  EXPECT_EQ(ok.log.baro.size(), 2u);
  EXPECT_TRUE(ok.log.imu.empty());

  put("baro_data.csv", "time_us,alt\n1,2\n");
  expect_error(dir, "baro_data.csv:1: header 'time_us,alt', expected 'time_us,height'");
  put("baro_data.csv", "time_us,height\n1,2\n3,x\n");
  expect_error(dir, "baro_data.csv:3: height: 'x' is not a number");
  put("baro_data.csv", "time_us,height\n1,2,3\n");
  expect_error(dir, "baro_data.csv:2: 3 fields, expected 2");
  put("baro_data.csv", "time_us,height\n5,2\n4,2\n");
  expect_error(dir, "baro_data.csv:3: time_us goes backwards");
  put("baro_data.csv", "time_us,height\n1,inf\n");
  expect_error(dir, "baro_data.csv:2: height: 'inf' is not a number");
  put("baro_data.csv", "");
  expect_error(dir, "baro_data.csv:1: no header line");
  put("imu_data.csv",
      "time_us,gyro_dt,del_ang_0,del_ang_1,del_ang_2,accel_dt,del_vel_0,del_vel_1,del_vel_2\n"
      "1,0,0,0,0,0.004,0,0,0\n");
  expect_error(dir, "imu_data.csv:2: gyro_dt and accel_dt must be > 0");
  const std::string gps_header =
      "time_us,pos_error,spd_error,hgt_error,pos_ned_0,pos_ned_1,pos_ned_2,vel_ned_0,vel_ned_1,"
      "vel_ned_2\n";
  put("gps_data.csv", gps_header);
  expect_error(dir, "gps_data.csv:1: expected a '#' comment line");
  put("gps_data.csv", "# start_index=1\n" + gps_header);
  expect_error(dir, "gps_data.csv:1: the comment line has no refLLH");
  put("gps_data.csv", "# refLLH=[1, y, 3]\n" + gps_header);
  expect_error(dir, "gps_data.csv:1: refLLH: ' y' is not a number");
  put("gps_data.csv", "# refLLH=[1.5, -2, 3]\n" + gps_header + "7,1,2,3,4,5,6,7,8,9\n");
  const Px4ReplayLog gps = read_px4_replay_csv(dir);
  EXPECT_EQ(gps.ref_lat_deg, 1.5);
  EXPECT_EQ(gps.ref_lon_deg, -2.0);
  ASSERT_EQ(gps.log.gnss.size(), 1u);
  EXPECT_EQ(gps.log.gnss[0].p_n, Vec<3>(4, 5, 6));
  EXPECT_EQ(gps.log.gnss[0].vertical_accuracy_m, 3.0);
  EXPECT_EQ(gps.log.gnss[0].speed_accuracy_mps, 2.0);
  fs::remove_all(dir);
}

// Fields in strtod's forms (a '+', hexadecimal) read; what strtod does not take, or takes as
// infinite or nan, does not.
TEST(Px4ReplayCsv, GivenStrtodFormsThenTheyReadAndOthersAreRefused) {
  const fs::path dir = fresh_dir("px4_strtod");
  std::ofstream(dir / "baro_data.csv") << "time_us,height\n+1,0x1.8p1\n2,-0X10\n3,+.5e1\n";
  const Px4ReplayLog r = read_px4_replay_csv(dir);
  ASSERT_EQ(r.log.baro.size(), 3u);
  EXPECT_EQ(r.log.baro[0].t_s, 1e-6);
  EXPECT_EQ(r.log.baro[0].altitude_m, 3.0);
  EXPECT_EQ(r.log.baro[1].altitude_m, -16.0);
  EXPECT_EQ(r.log.baro[2].altitude_m, 5.0);
  for (const char* bad : {"++1", "+-1", "0x", "0x-1", "1 ", " 1", "+inf", "-nan", "0xinf", "1,5", "", "1e"}) {
    std::ofstream(dir / "baro_data.csv") << "time_us,height\n1," << bad << "\n";
    expect_error(dir, "baro_data.csv:2: ");
  }
  fs::remove_all(dir);
}

// Echoed input is cut to 60 bytes with its length; a line over 64 KiB is refused by number
// without reading it whole.
TEST(Px4ReplayCsv, GivenLongInputThenTheErrorQuotesItCutAndRefusesLongLines) {
  const fs::path dir = fresh_dir("px4_long");
  const auto put = [&](const std::string& text) { std::ofstream(dir / "baro_data.csv") << text; };
  put("time_us,height\n1," + std::string(1000, 'y') + "\n");
  expect_error(dir, "baro_data.csv:2: height: '" + std::string(60, 'y') + "…' (1000 bytes) is not a number");
  put("time_us,height\n1,2\n1," + std::string(70'000, '9') + "\n");
  expect_error(dir, "baro_data.csv:3: line longer than 65536 bytes");
  put(std::string(10'000'000, 'h'));  // no newline at all
  expect_error(dir, "baro_data.csv:1: line longer than 65536 bytes");
  put(std::string(5000, 'h') + "\n");
  expect_error(
      dir, "baro_data.csv:1: header '" + std::string(60, 'h') + "…' (5000 bytes), expected 'time_us,height'");
  fs::remove_all(dir);
}

}  // namespace test_px4_replay_csv
}  // namespace uavkf::io
