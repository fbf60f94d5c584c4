find_package(GTest REQUIRED)
include(GoogleTest)

# Everything ctest runs, so `make test` builds only that (not the benchmarks): the test
# executables, the tool and the example (their ctest cases), and the installed targets.
add_custom_target(uavkf_test_programs)
add_dependencies(uavkf_test_programs uavkf_eval uavkf_nav uavkf_sim uavkf_io uavkf_sysid uavkf_fdi uavkf_control)
if(TARGET uavkf_cli)
  add_dependencies(uavkf_test_programs uavkf_cli)
endif()
if(TARGET example_range_bearing_tracking)
  add_dependencies(uavkf_test_programs example_range_bearing_tracking)
endif()

# Tests are grouped per layer, one executable a group (fewer links, one precompiled header a
# set of flags): core, filters, sim, nav, io, eval, sysid, scenario; `integration` holds the Monte
# Carlo statistics and the simulated-flight tests, which the sanitizer build (-O0 elsewhere)
# compiles at -O1 or they would run for minutes under ASan, as it does `nav` (real-flight
# replays through the library's optimised INS) and `sysid` (simulated flights through the
# optimised identification library); `allocation` holds the tests that
# count heap allocations with the one shared counting allocator (support/counting_allocator),
# optimised too for its Monte Carlo flights (one level per executable: the linker keeps one copy
# of each inline Eigen function, and an -O0 copy would slow the optimised callers).
# Every group sees the data directories beside the project (../shared/data): the tests that
# need them skip without them.
set(UAVKF_SHARED_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
set(UAVKF_TEST_DEFINITIONS
    UAVKF_PX4_ULOG_DIR="${UAVKF_SHARED_DATA}/px4_ulog"
    UAVKF_PX4_REPLAY_DIR="${UAVKF_SHARED_DATA}/px4_replay_optical_flow"
    UAVKF_BROAD_DIR="${UAVKF_SHARED_DATA}/broad"
    UAVKF_THRUST_STAND_DIR="${UAVKF_SHARED_DATA}/crazyflie_thrust_stand"
    UAVKF_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Boost.Math: the reference the header-only chi-square is checked against

# Every test parses the same headers (GoogleTest, Eigen, the core): they are precompiled once
# per set of compile flags and reused by the groups of that set — except by the allocation
# group, which configures Eigen (its malloc check, its assert) before including it.
function(uavkf_test_pch name)
  add_library(${name} OBJECT support/pch.cpp)
  target_link_libraries(${name} PRIVATE uavkf::uavkf GTest::gtest)
  target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <Eigen/Dense> <Eigen/Geometry> <uavkf/core.hpp>)
endfunction()
uavkf_test_pch(uavkf_test_pch)
if(UAVKF_SANITIZE)
  uavkf_test_pch(uavkf_test_pch_o1)
  target_compile_options(uavkf_test_pch_o1 PRIVATE -O1)
endif()

# uavkf_test_group(NAME [OPTIMISED] [NO_PCH] SOURCES ...): one executable, test_NAME; its
# tests are discovered when ctest runs (not at build time).
function(uavkf_test_group name)
  cmake_parse_arguments(G "OPTIMISED;NO_PCH" "" "SOURCES" ${ARGN})
  set(target test_${name})
  add_executable(${target} ${G_SOURCES})
  add_dependencies(uavkf_test_programs ${target})
  target_link_libraries(${target} PRIVATE uavkf::uavkf GTest::gtest GTest::gtest_main)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE ${UAVKF_TEST_DEFINITIONS})
  set(pch uavkf_test_pch)
  if(UAVKF_SANITIZE AND G_OPTIMISED)
    target_compile_options(${target} PRIVATE -O1)
    set(pch uavkf_test_pch_o1)
  endif()
  if(NOT G_NO_PCH)
    target_precompile_headers(${target} REUSE_FROM ${pch})
  endif()
  # Compiled four sources at a time (a unity build): the files of a group instantiate the same
  # filters, and one translation unit instantiates and code-generates each once — measured
  # under the sanitizer flags, three filter tests in 30 CPU-s together against 62 one by one.
  # Each test file keeps its helpers in a namespace named after the file, so they cannot clash.
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST)
endfunction()

uavkf_test_group(core SOURCES
  core/test_manifold.cpp
  core/test_numerics.cpp
  core/test_jacobian.cpp)
target_link_libraries(test_core PRIVATE Boost::headers)
uavkf_test_group(filters SOURCES
  filters/test_filter_equivalence.cpp
  filters/test_two_stage_kf.cpp
  filters/test_filter_properties.cpp
  filters/test_smoothers.cpp
  filters/test_bad_input.cpp
  filters/test_manifold_filters.cpp
  filters/test_imm.cpp)
uavkf_test_group(sim SOURCES
  sim/test_quadrotor.cpp)
uavkf_test_group(nav OPTIMISED SOURCES
  nav/test_ins_mag_wind.cpp
  nav/test_ins_replay.cpp
  nav/test_ins_fault_exclusion.cpp)
uavkf_test_group(io SOURCES
  io/test_flight_log_csv.cpp
  io/test_ulog.cpp
  io/test_input_file.cpp
  io/test_px4_replay_csv.cpp
  io/test_broad_reader.cpp)
target_link_libraries(test_io PRIVATE HDF5::HDF5)  # the BROAD reader's test writes its own small files
uavkf_test_group(eval SOURCES
  eval/test_attitude_error.cpp
  eval/test_consistency_metrics.cpp
  eval/test_tracking_monte_carlo.cpp)
uavkf_test_group(sysid OPTIMISED SOURCES
  sysid/test_recursive_least_squares.cpp
  sysid/test_battery_soc.cpp
  sysid/test_quadrotor_identification.cpp
  sysid/test_short_period.cpp)
target_link_libraries(test_sysid PRIVATE uavkf_scenario)  # scenario/simulated_quadrotor.hpp
uavkf_test_group(fdi OPTIMISED SOURCES
  fdi/test_aid_exclusion.cpp
  fdi/test_detectors.cpp
  fdi/test_redundant_imu_bank.cpp
  fdi/test_residual_monitor.cpp
  fdi/test_rotor_effectiveness.cpp)
target_link_libraries(test_fdi PRIVATE uavkf_scenario)  # scenario/simulated_quadrotor.hpp
uavkf_test_group(control OPTIMISED SOURCES
  control/test_dare.cpp
  control/test_closed_loop.cpp)
uavkf_test_group(scenario SOURCES
  scenario/test_scenario.cpp)
target_link_libraries(test_scenario PRIVATE uavkf_scenario)
uavkf_test_group(integration OPTIMISED SOURCES
  filters/test_adaptive_noise.cpp
  filters/test_robust_policies.cpp
  filters/test_consistency.cpp
  filters/test_guaranteed_cost_kf.cpp
  filters/test_riccati.cpp
  filters/test_soak.cpp
  sim/test_imu.cpp
  sim/test_simulator.cpp
  sim/test_faults.cpp
  sim/test_flight_controller.cpp
  sim/test_aiding_sensors.cpp
  sim/test_wind.cpp
  sim/test_battery.cpp
  nav/test_kalman_ahrs.cpp
  nav/test_broad_baselines.cpp
  nav/test_ins_ekf.cpp
  nav/test_heading_alignment.cpp
  nav/test_ins_smoother.cpp)
target_link_libraries(test_integration PRIVATE nlohmann_json::nlohmann_json)
uavkf_test_group(allocation OPTIMISED NO_PCH SOURCES
  support/counting_allocator.cpp
  filters/test_no_allocation.cpp
  nav/test_complementary_filters.cpp
  nav/test_fusion_horizon.cpp
  nav/test_altitude_kf.cpp)

# The sources follow .clang-format.
find_program(UAVKF_CLANG_FORMAT NAMES clang-format clang-format-14 REQUIRED)
add_test(NAME format_check
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DCLANG_FORMAT=${UAVKF_CLANG_FORMAT}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/format/check_format.cmake)

# A downstream project builds against an install tree through find_package(uavkf).
set(UAVKF_CONSUMER_FLAGS "")
if(UAVKF_SANITIZE)
  set(UAVKF_CONSUMER_FLAGS "-fsanitize=address,undefined")
endif()
add_test(NAME install_and_find_package
         COMMAND ${CMAKE_COMMAND}
                 -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
                 "-DCONSUMER_FLAGS=${UAVKF_CONSUMER_FLAGS}"
                 -DCONSUMER_CXX=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 600 COST 26)  # starts first: see cli_demo's COST

# The command-line tool: output shape and exit codes (0 success, 2 usage error).
if(TARGET uavkf_cli)
  function(uavkf_cli_test name expected match)
    add_test(NAME ${name}
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli> "-DARGS=${ARGN}"
                     -DEXPECTED=${expected} "-DMATCH=${match}"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  endfunction()
  uavkf_cli_test(cli_help 0 "demo.*compare.*report" --help)
  uavkf_cli_test(cli_unknown_flag 2 "" demo --no-such-flag)
  uavkf_cli_test(cli_no_subcommand 2 "")
  uavkf_cli_test(cli_bad_threads 2 "" demo --threads 0)
  # A small campaign: the table, the verdicts in words, the files; run twice, the second
  # run reuses every finished run (resumable).
  set(UAVKF_COMPARE_DIR ${CMAKE_CURRENT_BINARY_DIR}/cli_compare)
  add_test(NAME cli_compare_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${UAVKF_COMPARE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_demo
                                          ${CMAKE_CURRENT_BINARY_DIR}/cli_compare_identification)
  uavkf_cli_test(cli_compare 0
                 "8 runs made, 0 reused.*== outliers \\(tracking, outliers, case outliers\\).*Huber-KF.*Most accurate: Huber-KF .*Consistent: Huber-KF; overconfident: KF\\..*== attitude.*mekf.*mahony.*Cheapest: .*Results in"
                 compare ${CMAKE_CURRENT_SOURCE_DIR}/cli/small_suite.toml -o ${UAVKF_COMPARE_DIR} --threads 2 --no-progress)
  uavkf_cli_test(cli_compare_resumes 0 "0 runs made, 8 reused"
                 compare ${CMAKE_CURRENT_SOURCE_DIR}/cli/small_suite.toml -o ${UAVKF_COMPARE_DIR} --no-progress)
  set_tests_properties(cli_compare PROPERTIES DEPENDS cli_compare_clean)
  set_tests_properties(cli_compare_resumes PROPERTIES DEPENDS cli_compare)
  # A malformed suite: the error names the file, the line and the key.
  add_test(NAME cli_compare_bad_suite
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=compare;${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_suite.toml;-o;${CMAKE_CURRENT_BINARY_DIR}/cli_bad"
                   -DEXPECTED=1 "-DERROR_MATCH=bad_suite.toml:7: scenario\\[0\\]\\.estimators: 'Kalman' is not one of"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  uavkf_cli_test(cli_compare_missing_suite 2 "" compare ${CMAKE_CURRENT_BINARY_DIR}/no_such_suite.toml)
  # An output folder that exists as a file, and an unflyable flight, are refused before any run.
  add_test(NAME cli_compare_output_is_a_file
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=compare;${CMAKE_CURRENT_SOURCE_DIR}/cli/small_suite.toml;-o;${CMAKE_CURRENT_SOURCE_DIR}/cli/small_suite.toml"
                   -DEXPECTED=1 "-DERROR_MATCH=small_suite.toml: exists and is not a folder"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  add_test(NAME cli_compare_unflyable_flight
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=compare;${CMAKE_CURRENT_SOURCE_DIR}/cli/unflyable_suite.toml;-o;${CMAKE_CURRENT_BINARY_DIR}/cli_unflyable"
                   -DEXPECTED=1
                   "-DERROR_MATCH=unflyable_suite.toml:10: scenario\\[0\\]\\.flight: simulation: duration_s x physics_rate_hz = 1e\\+12 steps"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  # The identification application: a config by file and one inline, the filters against the
  # batch fit, parameter errors in percent; a method the model does not have is refused.
  uavkf_cli_test(cli_compare_identification 0
                 "10 runs made.*== fixed wing \\(identification, nominal, config [^)]*fixed_wing\\.toml\\).*EKF +EKF +0\\.[0-9]+ .*output error +batch .*RLS +KF .*parameter RMS relative error.*over the whole run at once: output error.*== fixed wing, inline.*IEKF"
                 compare ${CMAKE_CURRENT_SOURCE_DIR}/cli/identification_suite.toml -o ${CMAKE_CURRENT_BINARY_DIR}/cli_compare_identification --threads 2 --no-progress)
  set_tests_properties(cli_compare_identification PROPERTIES DEPENDS cli_compare_clean)
  add_test(NAME cli_compare_identification_wrong_method
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=compare;${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_identification_suite.toml;-o;${CMAKE_CURRENT_BINARY_DIR}/cli_bad_identification"
                   -DEXPECTED=1 "-DERROR_MATCH=bad_identification_suite.toml:7: scenario\\[0\\]\\.estimators: 'coulomb counting' is not one of: EKF, IEKF, UKF, output error, RLS"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  # The control application: closed-loop rows by law and feedback, a feed-forward and a
  # fault-tolerant row with their figures (8 s flights, one seed).
  set(UAVKF_COMPARE_CONTROL_DIR ${CMAKE_CURRENT_BINARY_DIR}/cli_compare_control)
  add_test(NAME cli_compare_control_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${UAVKF_COMPARE_CONTROL_DIR}
                                                  ${UAVKF_COMPARE_CONTROL_DIR}_default_rows)
  uavkf_cli_test(cli_compare_control 0
                 "5 runs made, 0 reused.*== circle in wind \\(control, model-error, flight [^)]*\\) ==.*PID \\(truth\\) +truth +0\\.[0-9]+ .*LQR \\(EKF\\) +EKF +0\\.[0-9]+ .*PID \\(EKF\\) \\+ wind feed-forward +EKF .*RMSE: tracking RMSE \\(m\\), over 1 seeds.*peak \\(m\\) +effort \\(rad/s\\).*wind \\(m/s\\).*== rotor loss \\(control, faults.*PID \\(EKF\\) \\+ fault-tolerant +EKF .*re-allocated \\(s\\) +before fault \\(m\\) +during \\(m\\).*PID \\(EKF\\) \\+ fault-tolerant +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ .*Results in"
                 compare ${CMAKE_CURRENT_SOURCE_DIR}/cli/control_suite.toml -o ${UAVKF_COMPARE_CONTROL_DIR} --threads 2 --no-progress)
  set_tests_properties(cli_compare_control PROPERTIES DEPENDS cli_compare_control_clean)
  # Its default rows on a windless flight with a rotor fault: the twelve law x feedback rows and
  # the six fault-tolerant ones (18 runs: no feed-forward row without wind).
  uavkf_cli_test(cli_compare_control_default_rows 0
                 "18 runs made, 0 reused.*PID \\(truth\\) +truth .*sliding mode \\(AHRS\\) +EKF .*PID \\(truth\\) \\+ fault-tolerant +truth .*sliding mode \\(EKF\\) \\+ fault-tolerant +EKF "
                 compare ${CMAKE_CURRENT_SOURCE_DIR}/cli/control_default_rows_suite.toml
                 -o ${UAVKF_COMPARE_CONTROL_DIR}_default_rows --threads 2 --no-progress)
  set_tests_properties(cli_compare_control_default_rows PROPERTIES DEPENDS cli_compare_control_clean)
  # A closed-loop scenario: `uavkf simulate` prints the tracking figures and writes control.csv.
  uavkf_cli_test(cli_simulate_closed_loop 0
                 "simulating closed_loop_scenario.*closed loop: LQR on the EKF.*tracking from 1\\.0 s: RMSE 0\\.[0-9]+ m, peak 0\\.[0-9]+ m.*written to [^\n]* with control\\.csv"
                 simulate ${CMAKE_CURRENT_SOURCE_DIR}/cli/closed_loop_scenario.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/cli_simulate_closed_loop --no-progress)
  add_test(NAME cli_simulate_closed_loop_csv
           COMMAND ${CMAKE_COMMAND} -DEXE=${CMAKE_COMMAND}
                   "-DARGS=-E;cat;${CMAKE_CURRENT_BINARY_DIR}/cli_simulate_closed_loop/control.csv" -DEXPECTED=0
                   "-DMATCH=^t_s,ref_p_n_x,ref_p_n_y,ref_p_n_z,fed_p_n_x,fed_p_n_y,fed_p_n_z,fed_v_n_x,fed_v_n_y,fed_v_n_z,cmd_0,cmd_1,cmd_2,cmd_3\n0\\.01,"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  set_tests_properties(cli_simulate_closed_loop_csv PROPERTIES DEPENDS cli_simulate_closed_loop)
  uavkf_cli_test(cli_report_no_results 1 "" report ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  uavkf_cli_test(cli_simulate 0 "simulating hover.*samples: truth 6000, imu 15000, gnss 300.*written to"
                 simulate ${PROJECT_SOURCE_DIR}/scenarios/hover.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/cli_simulate_log --no-progress)
  uavkf_cli_test(cli_simulate_bad_scenario 1 "" simulate ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_scenario.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/cli_simulate_bad)
  uavkf_cli_test(cli_simulate_missing_argument 2 "" simulate)
  uavkf_cli_test(cli_attitude_bench_missing_dir 2 "" attitude-bench --broad ${CMAKE_CURRENT_BINARY_DIR}/no_such_dir)
  uavkf_cli_test(cli_attitude_bench_no_trials 1 "" attitude-bench --broad ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  uavkf_cli_test(cli_attitude_bench_unknown_estimator 2 "" attitude-bench --broad ${CMAKE_CURRENT_SOURCE_DIR}/cli
                 --estimator kalman)
  uavkf_cli_test(cli_identify_missing_file 2 "" identify --thrust-stand ${CMAKE_CURRENT_BINARY_DIR}/no_such.csv)
  uavkf_cli_test(cli_identify_not_a_thrust_stand 1 "" identify --thrust-stand ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_scenario.toml)
  # The shipped battery config: every parameter with its estimate, σ and truth, and the SOC
  # error 60 s after a 30% error at the start.
  uavkf_cli_test(cli_identify_battery_json 0
                 "\"parameters\": \{.*\"SOC\": \{[^}]*\"estimate\": 0\\.[0-9]+,[^}]*\"sigma\": [0-9.e-]+,[^}]*\"truth\": 0\\.[0-9]+.*\"R0\".*\"R1\".*\"C1\".*\"capacity\".*\"soc_error\": \{[^}]*\"at_s\": 60"
                 identify ${PROJECT_SOURCE_DIR}/identify/battery.toml --json)
  # The quadrotor (joint state-parameter EKF on a simulated excitation flight) and the
  # fixed-wing short-period derivatives: one parameter per coefficient, with σ and truth.
  uavkf_cli_test(cli_identify_quadrotor_json 0
                 "\"parameters\": \{.*\"mass\": \{[^}]*\"truth\": 1\\.5.*\"k_T\": \{[^}]*\"estimate\": 6\\.[0-9]+e-06,[^}]*\"sigma\".*\"k_Q\".*\"drag_xy\".*\"drag_z\".*\"rotor_drag\".*\"J_x\".*\"J_y\".*\"J_z\".*\"motor_time_constant\""
                 identify ${PROJECT_SOURCE_DIR}/identify/quadrotor.toml --json)
  uavkf_cli_test(cli_identify_fixed_wing_json 0
                 "\"parameters\": \{.*\"C_L_alpha\": \{[^}]*\"estimate\": 5\\.[0-9]+,[^}]*\"truth\": 5\\.61.*\"C_L_delta_e\".*\"C_m_alpha\".*\"C_m_q\".*\"C_m_delta_e\""
                 identify ${PROJECT_SOURCE_DIR}/identify/fixed_wing.toml --json)
  uavkf_cli_test(cli_identify_fixed_wing_monte_carlo 0
                 "20 runs.*C_m_alpha.*%"
                 identify ${PROJECT_SOURCE_DIR}/identify/fixed_wing.toml --monte-carlo 20 --threads 2)
  add_test(NAME cli_identify_bad_config
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=identify;${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_identify.toml"
                   -DEXPECTED=1 "-DERROR_MATCH=bad_identify.toml:7: prior\\.state_of_charge_sigma: unknown key"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  uavkf_cli_test(cli_identify_nothing_to_identify 2 "" identify)
  add_test(NAME cli_identify_quadrotor_needs_every_command
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=identify;${CMAKE_CURRENT_SOURCE_DIR}/cli/quadrotor_identify_on_hover.toml"
                   -DEXPECTED=1 "-DERROR_MATCH=quadrotor_identify_on_hover.toml:4: scenario: truth_rate_hz must equal physics_rate_hz"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  set(UAVKF_THRUST_STAND_CSV ${PROJECT_SOURCE_DIR}/../shared/data/crazyflie_thrust_stand/cf2.1-stock-prop.csv)
  if(EXISTS ${UAVKF_THRUST_STAND_CSV})
    uavkf_cli_test(cli_identify_thrust_stand_json 0
                   "\"parameters\": \{.*\"k_T\": \{[^}]*\"estimate\": 2\\.[0-9]+e-08,[^}]*\"sigma\".*\"k_Q_over_efficiency\".*\"halves\".*\"k_T_relative_difference\": 0\\.0"
                   identify --thrust-stand ${UAVKF_THRUST_STAND_CSV} --json)
  else()
    message(STATUS "No thrust-stand sweep at ${UAVKF_THRUST_STAND_CSV}: the identify data test is skipped")
  endif()
  uavkf_cli_test(cli_replay_missing_log 2 "" replay ${CMAKE_CURRENT_BINARY_DIR}/no_such_log.ulg)
  uavkf_cli_test(cli_replay_not_a_ulog 1 "" replay ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_scenario.toml)
  set(UAVKF_PX4_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
  if(IS_DIRECTORY ${UAVKF_PX4_DATA}/px4_ulog AND IS_DIRECTORY ${UAVKF_PX4_DATA}/px4_replay_optical_flow)
    # With the residual tests (--fdi): their detections listed, for a ULog and a replay CSV set.
    uavkf_cli_test(cli_replay_ulog_without_gnss 0
                   "missing: [^\n]*no GNSS.*against PX4's onboard estimate: attitude.*residual tests \\(1 false alarm per hour[^\n]*detections in [0-9]+ episodes"
                   replay ${UAVKF_PX4_DATA}/px4_ulog/sample.ulg --fdi)
    uavkf_cli_test(cli_replay_csv_json 0
                   "\"detections\": \\[.*\"source\": \"range\".*\"statistic\": [0-9].*\"test\": \"chi2\".*\"fdi\": \\{.*\"first_gnss_fix_s\": 20[0-9].*\"gnss position\": \\{[^}]*\"accepted\": [1-9]"
                   replay ${UAVKF_PX4_DATA}/px4_replay_optical_flow --json --fdi)
    uavkf_cli_test(cli_replay_csv_smoothed_json 0
                   "\"filtered_at_smoothed_epochs\": \\{.*\"gnss_residuals\": \\{[^}]*\"fixes\": [1-9].*\"smoothed\": \\{[^}]*\"epochs\": [1-9][0-9]*,.*\"horizontal_position_rms_m\": [0-9]"
                   replay ${UAVKF_PX4_DATA}/px4_replay_optical_flow --smooth --json)
  else()
    message(STATUS "PX4 logs not in ${UAVKF_PX4_DATA}: the replay data tests are skipped")
  endif()
  set(UAVKF_BROAD_DATA ${PROJECT_SOURCE_DIR}/../shared/data/broad)
  if(IS_DIRECTORY ${UAVKF_BROAD_DATA})
    uavkf_cli_test(cli_attitude_bench_json 0
                   "\"estimators\".*\"madgwick-c\".*\"average\".*\"trials\".*\"02_undisturbed_slow_rotation_B\".*\"total_rmse_deg\": 1\\.49.*\"published\""
                   attitude-bench --broad ${UAVKF_BROAD_DATA} --estimator madgwick-c --json)
  else()
    message(STATUS "BROAD data not in ${UAVKF_BROAD_DATA}: the attitude-bench data test is skipped")
  endif()
endif()

# The Python package: pytest over the bound library and the report (rendered in headless
# Chromium). In the sanitized build the module is instrumented, so Python runs with the ASan
# runtime preloaded (leak checks off: the interpreter keeps its memory to the end).
if(TARGET _uavkf AND TARGET uavkf_cli)
  add_dependencies(uavkf_test_programs uavkf_python)
  set(UAVKF_PYTEST_ENV "PYTHONPATH=${UAVKF_PYTHON_BUILD_DIR}" "UAVKF_CLI=$<TARGET_FILE:uavkf_cli>"
      "UAVKF_SHARED_DATA=${PROJECT_SOURCE_DIR}/../shared/data" "MPLBACKEND=Agg" "PYTHONDONTWRITEBYTECODE=1")
  if(UAVKF_SANITIZE)
    # libstdc++ too: ASan intercepts __cxa_throw and must find the real one when it starts
    # (Python itself does not link libstdc++), or a C++ exception aborts the interpreter.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      set(UAVKF_LIBASAN ${UAVKF_ASAN_RUNTIME})  # the top-level CMakeLists.txt found it
    else()
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                      OUTPUT_VARIABLE UAVKF_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    endif()
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                    OUTPUT_VARIABLE UAVKF_LIBSTDCXX OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND UAVKF_PYTEST_ENV "LD_PRELOAD=${UAVKF_LIBASAN}:${UAVKF_LIBSTDCXX}" "ASAN_OPTIONS=detect_leaks=0")
  endif()
  # The main job (`make demo`): every estimator, the comparison printed, the report written
  # (two seeds instead of four: the same output, half the time).
  add_test(NAME cli_demo
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=demo;-o;${CMAKE_CURRENT_BINARY_DIR}/cli_demo;--no-progress;--seeds;2"
                   -DEXPECTED=0
                   "-DMATCH=== linear tracking.*== outliers.*Huber-KF.*== wrong measurement noise.*AUKF.*== uncertain parameters.*GuaranteedCost-KF.*== attitude on a figure-eight.*madgwick.*== INS with GNSS spikes.*Gated-Adaptive-EKF.*== fixed-wing short-period identification.*output error.*report written to .*report.html"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  set_tests_properties(cli_demo PROPERTIES ENVIRONMENT "${UAVKF_PYTEST_ENV}" TIMEOUT 600 DEPENDS cli_compare_clean)
  foreach(t filters sim_nav readers report identify fdi control)
    add_test(NAME python_${t}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests/test_${t}.py)
    set_tests_properties(python_${t} PROPERTIES ENVIRONMENT "${UAVKF_PYTEST_ENV}" TIMEOUT 600)
  endforeach()
  # The hostile-input corpus (scripts/hostile/corpus.py): a few cases of each kind on the
  # sanitized tool; `make hostile` runs all of it on the Release tool under a 4 GB limit.
  add_test(NAME hostile_corpus
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/hostile/corpus.py
                   ${CMAKE_CURRENT_BINARY_DIR}/hostile_corpus --tool $<TARGET_FILE:uavkf_cli>
                   --python ${Python3_EXECUTABLE} --pythonpath ${UAVKF_PYTHON_BUILD_DIR}
                   --shared ${PROJECT_SOURCE_DIR}/../shared/data --quick --limit-gb 0 --timeout 120 --jobs 1)
  set_tests_properties(hostile_corpus PROPERTIES ENVIRONMENT "${UAVKF_PYTEST_ENV}" TIMEOUT 900)
  # The longest of these start first on a fresh clone, which has no timings of an earlier run
  # (ctest orders by COST): otherwise the demo, numbered late, ran alone at the suite's end.
  # Seconds under the sanitizer build, measured.
  set_tests_properties(cli_demo PROPERTIES COST 26)
  set_tests_properties(python_sim_nav PROPERTIES COST 25)
  set_tests_properties(python_fdi PROPERTIES COST 16)
  set_tests_properties(cli_identify_quadrotor_json PROPERTIES COST 14)
  set_tests_properties(python_readers python_report PROPERTIES COST 13)
endif()

# The README's worked example runs and gates its outlier.
if(TARGET example_range_bearing_tracking)
  add_test(NAME example_range_bearing_tracking COMMAND ${CMAKE_COMMAND}
           -DEXE=$<TARGET_FILE:example_range_bearing_tracking> -DEXPECTED=0
           "-DMATCH=step 25: gated out[^\n]*\nposition"
           -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
endif()
