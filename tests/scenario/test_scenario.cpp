// Scenario files: what a file says reaches the simulation (and a [control] table the
// closed loop's options), every shipped scenario loads and flies (closed-loop ones in their
// loop), and every mistake is an error naming the file, the line and the key.
#include <filesystem>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "scenario/scenario.hpp"
#include "support/fifo_guard.hpp"

namespace uavkf::scenario {
namespace test_scenario {

std::string error_for(const std::string& text) {
  try {
    parse_scenario(text, "bad.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Scenario, ValuesReachTheConfiguration) {
  const Scenario s = parse_scenario(R"(
duration_s = 30
seed = 7
[vehicle]
preset = "crazyflie21"
[trajectory]
kind = "circle"
center_n = [0, 0, -1]
radius_m = 1.5
period_s = 8
[wind]
mean_n = [2, 0, 0]
turbulence = "light"
[[wind.gusts]]
start_s = 12
duration_s = 2
amplitude_n = [0, 4, 0]
[gnss]
rate_hz = 10
latency_s = 0.2
[[faults]]
sensor = "gnss"
kind = "dropout"
start_s = 10
end_s = 20
[[actuator_faults]]
rotor = 2
start_s = 5
effectiveness = 0.6
)",
                                    "circle.toml");
  EXPECT_EQ(s.name, "circle");
  EXPECT_EQ(s.config.duration_s, 30.0);
  EXPECT_EQ(s.config.seed, 7u);
  EXPECT_NEAR(s.config.vehicle.mass_kg, 0.027, 1e-12);
  ASSERT_TRUE(std::holds_alternative<sim::Circle>(s.config.trajectory));
  EXPECT_EQ(std::get<sim::Circle>(s.config.trajectory).radius_m, 1.5);
  EXPECT_EQ(s.config.wind.mean_n_mps, (Vec<3>{2, 0, 0}));
  EXPECT_EQ(s.config.wind.turbulence.wind_speed_20ft_mps, 7.7);
  ASSERT_EQ(s.config.wind.gusts.size(), 1u);
  EXPECT_EQ(s.config.wind.gusts[0].amplitude_n_mps, (Vec<3>{0, 4, 0}));
  EXPECT_EQ(s.config.gnss.rate_hz, 10.0);
  ASSERT_EQ(s.config.sensor_faults.size(), 1u);
  EXPECT_EQ(s.config.sensor_faults[0].end_s, 20.0);
  ASSERT_EQ(s.config.actuator_faults.size(), 1u);
  EXPECT_EQ(s.config.actuator_faults[0].rotor, 2);
  EXPECT_EQ(s.config.initial.p_n, (Vec<3>{1.5, 0, -1}));  // starts on the reference
}

TEST(Scenario, AidingSensorsAndDisturbances) {
  const Scenario s = parse_scenario(R"(
[gnss]
multipath_probability = 0.05
[mag]
latency_s = 0.01
[[mag.disturbances]]
position_n = [1, 0, 0]
moment_n_am2 = [0, 0, 3]
[range]
max_range_m = 12
max_tilt_deg = 20
ground_z_n_m = 0.5
[flow]
enabled = false
[uwb]
enabled = true
nlos_probability = 0.1
[[uwb.anchors]]
position_n = [4, 4, 0]
[[uwb.anchors]]
id = 9
position_n = [-4, 4, -2]
[[faults]]
sensor = "range"
kind = "stuck"
start_s = 1
)",
                                    "indoor.toml");
  const sim::SimulationConfig& c = s.config;
  EXPECT_EQ(c.gnss.multipath_probability, 0.05);
  EXPECT_EQ(c.mag.latency_s, 0.01);
  ASSERT_EQ(c.mag.disturbances.size(), 1u);
  EXPECT_EQ(c.mag.disturbances[0].moment_n_am2, (Vec<3>{0, 0, 3}));
  EXPECT_EQ(c.range.max_range_m, 12.0);
  EXPECT_NEAR(c.range.max_tilt_rad, 20.0 * 3.14159265358979 / 180.0, 1e-12);
  EXPECT_EQ(c.flow.ground_z_n_m, 0.5);  // one ground for both downward sensors
  EXPECT_FALSE(c.flow.enabled);
  ASSERT_EQ(c.uwb.anchors.size(), 2u);
  EXPECT_EQ(c.uwb.anchors[0].id, 0);
  EXPECT_EQ(c.uwb.anchors[1].id, 9);
  EXPECT_EQ(c.uwb.anchors[1].p_n, (Vec<3>{-4, 4, -2}));
  EXPECT_EQ(c.sensor_faults[0].channel, sim::SensorChannel::Range);
}

TEST(Scenario, MistakesNameFileLineAndKey) {
  EXPECT_EQ(error_for("[uwb]\nenabled = true\n"),
            "bad.toml:2: uwb.enabled: UWB needs at least one [[uwb.anchors]]");
  EXPECT_EQ(error_for("[uwb]\n[[uwb.anchors]]\nposition = [1, 2, 3]\n"),
            "bad.toml:3: uwb.anchors[0].position: unknown key");
  EXPECT_EQ(error_for("[range]\nmin_range_m = 5\nmax_range_m = 3\n"),
            "bad.toml:3: range.max_range_m: must be above min_range_m");
  EXPECT_EQ(error_for("[uwb]\n[[uwb.anchors]]\nid = 1\n[[uwb.anchors]]\nposition_n = [1, 0, 0]\n"),
            "bad.toml:4: uwb.anchors[1].id: anchor id 1 is used twice");
  EXPECT_EQ(error_for("[battery]\ncells = 4.5\n"), "bad.toml:2: battery.cells: expected an integer");
  EXPECT_EQ(error_for("[wind]\nturbulence = \"light\"\nturbulence_w20_mps = 3\n"),
            "bad.toml:3: wind.turbulence_w20_mps: give either turbulence or turbulence_w20_mps");
  EXPECT_EQ(error_for("duration_s = 10\n[gnss]\nrate_hzz = 5\n"), "bad.toml:3: gnss.rate_hzz: unknown key");
  EXPECT_EQ(error_for("duration_s = \"long\"\n"), "bad.toml:1: duration_s: expected a number");
  EXPECT_EQ(error_for("duration_s = -3\n"), "bad.toml:1: duration_s: value -3 is outside [0, inf]");
  EXPECT_EQ(error_for("[trajectory]\nkind = \"spiral\"\n"),
            "bad.toml:2: trajectory.kind: 'spiral' is not one of: hover, step, circle, "
            "figure_eight, waypoints");
  EXPECT_EQ(error_for("[wind]\nmean_n = [1, 2]\n"),
            "bad.toml:2: wind.mean_n: expected an array of 3 numbers");
  EXPECT_EQ(error_for("[[faults]]\nsensor = \"gnss\"\nkind = \"dropout\"\nstart_s = 5\nend_s = 2\n"),
            "bad.toml:5: faults[0].end_s: must be after start_s");
  EXPECT_EQ(error_for("[[actuator_faults]]\nrotor = 7\n"),
            "bad.toml:2: actuator_faults[0].rotor: value 7 is outside [0, 3]");
  EXPECT_NE(error_for("duration_s = = 3\n").find("bad.toml:1: "), std::string::npos);  // TOML syntax
  EXPECT_EQ(error_for("[imu]\nunits = 0\n"), "bad.toml:2: imu.units: value 0 is outside [1, 16]");
  EXPECT_EQ(error_for("[imu]\nunits = 2\n[[faults]]\nsensor = \"gyro\"\nkind = \"stuck\"\nunit = 2\n"),
            "bad.toml:6: faults[0].unit: value 2 is outside [0, 1]");
  EXPECT_EQ(error_for("[imu]\nunits = 2\n[[faults]]\nsensor = \"baro\"\nkind = \"stuck\"\nunit = 1\n"),
            "bad.toml:6: faults[0].unit: only a gyro, accel or mag fault hits one inertial unit");
  // What once flew silently wrong: a NaN fault magnitude, a 5 m circle in a nanosecond.
  EXPECT_EQ(error_for("[[faults]]\nsensor = \"gnss\"\nkind = \"bias_step\"\nmagnitude = nan\n"),
            "bad.toml:4: faults[0].magnitude: expected a finite number or an array of 3 finite numbers");
  EXPECT_EQ(error_for("[trajectory]\nkind = \"circle\"\nradius_m = 5\nperiod_s = 1e-9\n"),
            "bad.toml:4: trajectory.period_s: 1.97392e+20 m/s^2 of reference acceleration, more than the 50 "
            "m/s^2 a multirotor can follow");
  // A hostile key is cut in the message.
  const std::string long_key = error_for(std::string(100'000, 'k') + " = 1\n");
  EXPECT_LT(long_key.size(), 200u) << long_key.substr(0, 200);
  EXPECT_NE(long_key.find("(100000 characters): unknown key"), std::string::npos) << long_key.substr(0, 200);
}

TEST(Scenario, GivenRedundantUnitsThenTheCountAndEachFaultsUnitReachTheConfiguration) {
  const Scenario s = parse_scenario(R"(
[imu]
units = 3
[[faults]]
sensor = "gyro"
kind = "bias_step"
unit = 2
magnitude = [0.05, 0, 0]
[[faults]]
sensor = "gnss"
kind = "dropout"
)",
                                    "units.toml");
  EXPECT_EQ(s.config.imu_units, 3);
  ASSERT_EQ(s.config.sensor_faults.size(), 2u);
  EXPECT_EQ(s.config.sensor_faults[0].unit, 2);
  EXPECT_EQ(s.config.sensor_faults[1].unit, 0);
  EXPECT_EQ(parse_scenario("", "one.toml").config.imu_units, 1);
}

TEST(Scenario, GivenAControlTableThenItsLawFeedbackAndModelReachTheOptions) {
  const Scenario s = parse_scenario(R"(
duration_s = 20
[vehicle]
mass_kg = 2.0
[mag]
declination_deg = 10
[control]
law = "sliding mode"
feedback = "UKF"
wind_feed_forward = true
fault_tolerant = true
model_mass_scale = 0.8
model_inertia_scale = 1.25
score_from_s = 4
)",
                                    "closed.toml");
  ASSERT_TRUE(s.control.has_value());
  const control::ClosedLoopOptions& o = *s.control;
  EXPECT_EQ(o.law, control::ControlLaw::SlidingMode);
  EXPECT_EQ(o.feedback, control::FeedbackSource::InsUkf);
  EXPECT_TRUE(o.wind_feed_forward);
  EXPECT_TRUE(o.fault_tolerant);
  ASSERT_TRUE(o.model.has_value());
  EXPECT_DOUBLE_EQ(o.model->mass_kg, 1.6);  // believed 20% lighter than the 2 kg vehicle
  EXPECT_EQ(s.config.vehicle.mass_kg, 2.0);
  EXPECT_TRUE(o.model->inertia_kgm2.isApprox(1.25 * s.config.vehicle.inertia_kgm2));
  EXPECT_EQ(o.model->thrust_coefficient, s.config.vehicle.thrust_coefficient);
  EXPECT_EQ(o.score_from_s, 4.0);
  EXPECT_NEAR(o.ins.ins.declination_rad, s.config.mag.declination_rad, 1e-15);

  const Scenario open = parse_scenario("duration_s = 5\n", "open.toml");
  EXPECT_FALSE(open.control.has_value());  // no table: the simulator's own loop
  const Scenario defaults = parse_scenario("[control]\n", "defaults.toml");
  ASSERT_TRUE(defaults.control.has_value());
  EXPECT_EQ(defaults.control->law, control::ControlLaw::CascadedPid);
  EXPECT_EQ(defaults.control->feedback, control::FeedbackSource::Truth);
  EXPECT_FALSE(defaults.control->wind_feed_forward || defaults.control->fault_tolerant);
  EXPECT_EQ(defaults.control->model->mass_kg, defaults.config.vehicle.mass_kg);
  EXPECT_EQ(parse_scenario("[control]\nlaw = \"LQR\"\nfeedback = \"EKF\"\n", "lqr.toml").control->feedback,
            control::FeedbackSource::InsEkf);
}

TEST(Scenario, GivenABadControlTableThenTheErrorNamesFileLineAndKey) {
  EXPECT_EQ(error_for("[control]\nlaw = \"MPC\"\n"),
            "bad.toml:2: control.law: 'MPC' is not one of: PID, LQR, sliding mode");
  EXPECT_EQ(error_for("[control]\nfeedback = \"ekf\"\n"),
            "bad.toml:2: control.feedback: 'ekf' is not one of: truth, EKF, UKF, AHRS");
  EXPECT_EQ(error_for("[control]\nlaw = \"PID\"\nmodel_mass_scale = 0\n"),
            "bad.toml:3: control.model_mass_scale: must be > 0");
  EXPECT_EQ(error_for("[control]\nmodel_inertia_scale = -0.5\n"),
            "bad.toml:2: control.model_inertia_scale: value -0.5 is outside [0, inf]");
  EXPECT_EQ(error_for("[control]\nwind_feed_forward = 1\n"),
            "bad.toml:2: control.wind_feed_forward: expected true or false");
  EXPECT_EQ(error_for("duration_s = 5\n[control]\nscore_from_s = 5\n"),
            "bad.toml:3: control.score_from_s: must be before the flight's end (duration_s)");
  EXPECT_EQ(error_for("[control]\ngain = 3\n"), "bad.toml:2: control.gain: unknown key");
  EXPECT_EQ(error_for("control = 3\n"), "bad.toml:1: control: expected a table");
}

TEST(Scenario, EveryShippedScenarioLoadsAndFlies) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(UAVKF_SCENARIO_DIR)) {
    if (entry.path().extension() != ".toml") continue;
    Scenario s = load_scenario(entry.path());
    s.config.duration_s = std::min(s.config.duration_s, 2.0);  // a short flight each
    const FlightLog log =
        s.control ? control::fly_closed_loop(s.config, *s.control).log : sim::simulate(s.config);
    EXPECT_FALSE(log.imu.empty()) << entry.path();
    EXPECT_TRUE(log.truth.back().p_n.allFinite()) << entry.path();
    ++n;
  }
  EXPECT_GE(n, 5);
  EXPECT_THROW(load_scenario("no/such/file.toml"), ScenarioError);
}

// A directory, a FIFO or a device given as the scenario file is refused by name and kind
// (before opening: a FIFO would block the open), not flown as the default hover.
TEST(Scenario, GivenADirectoryOrAFifoAsTheFileThenItIsRefused) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("uavkf_test_" + std::to_string(::getpid()) + "_scenario_special");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "flight.toml");
  const auto error_of = [](const std::filesystem::path& file) {
    try {
      load_scenario(file);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(dir / "flight.toml"),
            (dir / "flight.toml").string() + ": not a regular file (a directory)");
  {
    const test_support::FifoGuard fifo(dir / "fifo.toml");
    ASSERT_TRUE(fifo.created());
    EXPECT_EQ(error_of(dir / "fifo.toml"), (dir / "fifo.toml").string() + ": not a regular file (a FIFO)");
  }
  EXPECT_EQ(error_of(dir / "none.toml"), (dir / "none.toml").string() + ": no such file");
  std::filesystem::remove_all(dir);
}

}  // namespace test_scenario
}  // namespace uavkf::scenario
