// The flight-log directory format: a simulated log survives the round trip bit for bit, and
// every kind of malformed file is an error naming the file, the line and the reason.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "uavkf/io/flight_log_csv.hpp"
#include "uavkf/sim/simulator.hpp"

namespace uavkf::io {
namespace test_flight_log_csv {

namespace fs = std::filesystem;

// Per process, so concurrent test runs (two build trees, ctest -j) do not share a directory.
fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("uavkf_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  return dir;
}

// Every stream on, UWB too, so each file's columns are exercised.
TEST(FlightLogCsv, RoundTripIsBitIdentical) {
  sim::SimulationConfig c;
  c.duration_s = 2.0;
  c.uwb.enabled = true;
  c.uwb.anchors = {{1, Vec<3>{5, 5, -3}}, {2, Vec<3>{-5, 5, 0}}, {7, Vec<3>{0, -5, -1}}};
  FlightLog log = sim::simulate(c);
  log.source = "simulation: round trip";
  const fs::path dir = fresh_dir("round_trip");
  write_flight_log(dir, log);
  const FlightLog back = read_flight_log(dir);
  EXPECT_EQ(back.source, log.source);
  ASSERT_EQ(back.imu.size(), log.imu.size());
  ASSERT_EQ(back.truth.size(), log.truth.size());
  ASSERT_EQ(back.gnss.size(), log.gnss.size());
  ASSERT_EQ(back.motors.size(), log.motors.size());
  for (std::size_t k = 0; k < log.imu.size(); ++k) {
    EXPECT_EQ(back.imu[k].t_s, log.imu[k].t_s);
    EXPECT_EQ(back.imu[k].gyro_radps, log.imu[k].gyro_radps);
    EXPECT_EQ(back.imu[k].delta_velocity_mps, log.imu[k].delta_velocity_mps);
  }
  for (std::size_t k = 0; k < log.truth.size(); ++k) {
    EXPECT_EQ(back.truth[k].q_nb.coeffs(), log.truth[k].q_nb.coeffs());
    EXPECT_EQ(back.truth[k].specific_force_b, log.truth[k].specific_force_b);
  }
  for (std::size_t k = 0; k < log.gnss.size(); ++k) {
    EXPECT_EQ(back.gnss[k].t_received_s, log.gnss[k].t_received_s);
    EXPECT_EQ(back.gnss[k].p_n, log.gnss[k].p_n);
  }
  EXPECT_EQ(back.baro.back().altitude_m, log.baro.back().altitude_m);
  EXPECT_EQ(back.baro.back().t_received_s, log.baro.back().t_received_s);
  EXPECT_EQ(back.mag.back().field_b_gauss, log.mag.back().field_b_gauss);
  EXPECT_EQ(back.motors.back().speed_radps, log.motors.back().speed_radps);
  ASSERT_FALSE(log.range.empty());
  ASSERT_FALSE(log.flow.empty());
  ASSERT_FALSE(log.uwb.empty());
  ASSERT_EQ(back.range.size(), log.range.size());
  ASSERT_EQ(back.flow.size(), log.flow.size());
  ASSERT_EQ(back.uwb.size(), log.uwb.size());
  ASSERT_EQ(back.uwb_anchors.size(), 3u);
  EXPECT_EQ(back.uwb_anchors[2].id, 7);
  EXPECT_EQ(back.uwb_anchors[2].p_n, log.uwb_anchors[2].p_n);
  EXPECT_EQ(back.range.back().range_m, log.range.back().range_m);
  EXPECT_EQ(back.flow.back().flow_rad, log.flow.back().flow_rad);
  EXPECT_EQ(back.flow.back().gyro_rad, log.flow.back().gyro_rad);
  EXPECT_EQ(back.flow.back().quality, log.flow.back().quality);
  EXPECT_EQ(back.uwb.back().anchor, log.uwb.back().anchor);
  EXPECT_EQ(back.uwb.back().range_m, log.uwb.back().range_m);
  ASSERT_EQ(back.battery.size(), log.battery.size());
  for (std::size_t k = 0; k < log.battery.size(); ++k) {
    EXPECT_EQ(back.battery[k].voltage_v, log.battery[k].voltage_v);
    EXPECT_EQ(back.battery[k].current_a, log.battery[k].current_a);
  }
  EXPECT_EQ(std::isnan(back.truth.back().battery_soc), std::isnan(log.truth.back().battery_soc));
  if (!std::isnan(log.truth.back().battery_soc)) {
    EXPECT_EQ(back.truth.back().battery_soc, log.truth.back().battery_soc);
  }
}

TEST(FlightLogCsv, GivenRedundantUnitsThenTheirStreamsRoundTripAndNoStaleUnitFileStays) {
  // GIVEN a flight with three inertial units, written over a directory that held four
  sim::SimulationConfig c;
  c.duration_s = 1.0;
  c.imu_units = 4;
  const fs::path dir = fresh_dir("units");
  write_flight_log(dir, sim::simulate(c));
  c.imu_units = 3;
  const FlightLog log = sim::simulate(c);
  write_flight_log(dir, log);
  // WHEN it is read back
  const FlightLog back = read_flight_log(dir);
  // THEN units 1 and 2 are bit-identical in imu_1.csv, imu_2.csv, mag_1.csv, mag_2.csv, and unit 3's files
  // are gone
  EXPECT_TRUE(fs::exists(dir / "imu_2.csv"));
  EXPECT_FALSE(fs::exists(dir / "imu_3.csv"));
  EXPECT_FALSE(fs::exists(dir / "mag_3.csv"));
  ASSERT_EQ(back.redundant_imu.size(), 2u);
  ASSERT_EQ(back.redundant_mag.size(), 2u);
  for (std::size_t u = 0; u < 2; ++u) {
    ASSERT_EQ(back.redundant_imu[u].size(), log.redundant_imu[u].size());
    ASSERT_EQ(back.redundant_mag[u].size(), log.redundant_mag[u].size());
    EXPECT_EQ(back.redundant_imu[u].back().gyro_radps, log.redundant_imu[u].back().gyro_radps);
    EXPECT_EQ(back.redundant_imu[u].back().accel_mps2, log.redundant_imu[u].back().accel_mps2);
    EXPECT_EQ(back.redundant_mag[u].back().field_b_gauss, log.redundant_mag[u].back().field_b_gauss);
  }
  // AND a unit's IMU without its magnetometer file is refused, naming the directory
  fs::remove(dir / "mag_2.csv");
  try {
    read_flight_log(dir);
    ADD_FAILURE() << "a unit without its magnetometer file was read";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("2 redundant IMU files (imu_N.csv) but 1 magnetometer"),
              std::string::npos)
        << e.what();
  }
}

// nan is "not available" (truth a dataset lacks) and survives the trip.
TEST(FlightLogCsv, NanMarksAMissingValue) {
  FlightLog log;
  const double nan = std::nan("");
  log.truth.push_back({0.5, Vec<3>{1, 2, 3}, Vec<3>::Constant(nan), Eigen::Quaterniond::Identity(),
                       Vec<3>::Constant(nan), Vec<3>::Constant(nan), Vec<3>::Constant(nan), nan});
  const fs::path dir = fresh_dir("nan");
  write_flight_log(dir, log);
  const FlightLog back = read_flight_log(dir);
  ASSERT_EQ(back.truth.size(), 1u);
  EXPECT_EQ(back.truth[0].p_n, log.truth[0].p_n);
  EXPECT_TRUE(back.truth[0].v_n.array().isNaN().all());
  EXPECT_TRUE(std::isnan(back.truth[0].battery_soc));
}

TEST(FlightLogCsv, AMissingStreamIsEmpty) {
  FlightLog log;
  log.baro = {{0.1, 0.1, 2.0}, {0.2, 0.2, 2.1}};
  const fs::path dir = fresh_dir("partial");
  write_flight_log(dir, log);
  const FlightLog back = read_flight_log(dir);
  EXPECT_TRUE(back.imu.empty());
  EXPECT_TRUE(back.gnss.empty());
  EXPECT_EQ(back.baro.size(), 2u);
}

// Writes `text` as baro.csv and returns the error message read_flight_log gives.
std::string error_for(const std::string& text) {
  const fs::path dir = fresh_dir("malformed");
  fs::create_directories(dir);
  std::ofstream(dir / "baro.csv") << text;
  try {
    read_flight_log(dir);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

// UWB anchors are a list (any id order) of integer ids; ranges name their anchor by id.
TEST(FlightLogCsv, AnchorsAreAListWithIntegerIds) {
  FlightLog log;
  log.uwb_anchors = {{5, Vec<3>{1, 2, 3}}, {1, Vec<3>{4, 5, 6}}};
  const fs::path dir = fresh_dir("anchors");
  write_flight_log(dir, log);
  EXPECT_EQ(read_flight_log(dir).uwb_anchors.size(), 2u);
  std::ofstream(dir / "uwb.csv") << "t_s,t_received_s,anchor,range_m\n0.1,0.1,2.5,3\n";
  try {
    read_flight_log(dir);
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("uwb.csv:2: column 'anchor' is not an integer"), std::string::npos)
        << e.what();
  }
}

TEST(FlightLogCsv, MalformedFilesNameFileLineAndReason) {
  const std::string h = "t_s,t_received_s,altitude_m\n";
  EXPECT_NE(error_for("t,alt\n").find("baro.csv:1: header is 't,alt'"), std::string::npos);
  EXPECT_NE(error_for(h + "0.1,0.1,2\n0.2,0.2,x\n").find("baro.csv:3: column 'altitude_m' is not a number"),
            std::string::npos);
  EXPECT_NE(error_for(h + "0.1\n").find("baro.csv:2: 1 columns, expected 3"), std::string::npos);
  EXPECT_NE(error_for(h + "0.1,0.1,2,3\n").find("baro.csv:2: more than 3 columns"), std::string::npos);
  EXPECT_NE(error_for(h + "0.2,0.2,2\n0.1,0.1,2\n").find("baro.csv:3: t_s goes backwards"),
            std::string::npos);
  EXPECT_NE(error_for(h + "0.1,0.1,inf\n").find("baro.csv:2: column 'altitude_m'"), std::string::npos);
  EXPECT_NE(error_for(h + "nan,0.1,2\n").find("baro.csv:2: column 't_s' is not a number (finite)"),
            std::string::npos);
  EXPECT_NE(error_for(h + "0.1,0.1,nan\n").find("baro.csv:2: column 'altitude_m' is not a number (finite)"),
            std::string::npos);  // nan only where a source may lack a value (truth)
  EXPECT_NE(error_for("").find("baro.csv:1: empty file"), std::string::npos);
  EXPECT_THROW(read_flight_log(fresh_dir("does_not_exist")), FormatError);
}

// Numbers in strtod's forms: a leading '+' and hexadecimal read; "inf" does not.
TEST(FlightLogCsv, GivenStrtodFormsThenTheyRead) {
  const std::string h = "t_s,t_received_s,altitude_m\n";
  const fs::path dir = fresh_dir("strtod");
  fs::create_directories(dir);
  std::ofstream(dir / "baro.csv") << h << "+0.5,0x1p-1,-0x1.8P1\n";
  const FlightLog log = read_flight_log(dir);
  ASSERT_EQ(log.baro.size(), 1u);
  EXPECT_EQ(log.baro[0].t_s, 0.5);
  EXPECT_EQ(log.baro[0].t_received_s, 0.5);
  EXPECT_EQ(log.baro[0].altitude_m, -3.0);
  EXPECT_NE(error_for(h + "0.1,0.1,+inf\n").find("baro.csv:2: column 'altitude_m' is not a number (finite)"),
            std::string::npos);
  EXPECT_NE(error_for(h + "0.1,++0.1,2\n").find("baro.csv:2: column 't_received_s' is not a number"),
            std::string::npos);
  fs::remove_all(dir);
}

// A long header is quoted cut with its length; a line over 64 KiB is refused by number.
TEST(FlightLogCsv, GivenLongInputThenTheHeaderIsQuotedCutAndLongLinesRefused) {
  const std::string h = "t_s,t_received_s,altitude_m\n";
  EXPECT_NE(error_for(std::string(5000, 'h') + "\n")
                .find("baro.csv:1: header is '" + std::string(60, 'h') + "…' (5000 bytes), expected '"),
            std::string::npos);
  EXPECT_NE(error_for(h + "0.1,0.1,2\n0.2,0.2," + std::string(70'000, '1') + "\n")
                .find("baro.csv:3: line longer than 65536 bytes"),
            std::string::npos);
  EXPECT_NE(error_for(std::string(10'000'000, '1')).find("baro.csv:1: line longer than 65536 bytes"),
            std::string::npos);
}

}  // namespace test_flight_log_csv
}  // namespace uavkf::io
