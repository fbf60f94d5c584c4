find_package(GTest REQUIRED)
include(GoogleTest)

# Everything ctest runs, so `make test` builds only that (not the benchmarks): the test
# executables, the tool and the example (their ctest cases), and the installed targets.
add_custom_target(uavkf_test_programs)
add_dependencies(uavkf_test_programs uavkf)
if(TARGET uavkf_cli)
  add_dependencies(uavkf_test_programs uavkf_cli)
endif()
if(TARGET example_range_bearing_tracking)
  add_dependencies(uavkf_test_programs example_range_bearing_tracking)
endif()

# The sanitizer build compiles at -O0 (fast to build); the Monte Carlo tests would then run
# for minutes under ASan, so they alone are optimised (-O1) there. (test_ins_mag_wind is not:
# its flights are short, and the INS filters it runs are the library's optimised ones.)
set(UAVKF_O1_TESTS test_adaptive_noise test_robust_policies test_consistency test_guaranteed_cost_kf
    test_imm test_imu test_simulator test_faults test_flight_controller test_riccati test_aiding_sensors
    test_kalman_ahrs test_wind test_battery test_altitude_kf test_broad_baselines test_ins_ekf
    test_heading_alignment test_fusion_horizon)

# Every test parses the same headers (GoogleTest, Eigen, the library): they are precompiled
# once per set of compile flags and reused by every test of that set — except by the tests
# that configure Eigen (its malloc check, its assert) before including it.
set(UAVKF_NO_PCH_TESTS test_no_allocation test_fusion_horizon)
function(uavkf_test_pch name)
  add_library(${name} OBJECT support/pch.cpp)
  target_link_libraries(${name} PRIVATE uavkf::uavkf GTest::gtest)
  target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <Eigen/Dense> <Eigen/Geometry> <uavkf/uavkf.hpp>)
endfunction()
uavkf_test_pch(uavkf_test_pch)
if(UAVKF_SANITIZE)
  uavkf_test_pch(uavkf_test_pch_o1)
  target_compile_options(uavkf_test_pch_o1 PRIVATE -O1)
endif()

# One executable per test file; tests are discovered when ctest runs (not at build time).
function(uavkf_test name)
  add_executable(${name} ${ARGN})
  add_dependencies(uavkf_test_programs ${name})
  target_link_libraries(${name} PRIVATE uavkf::uavkf GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(UAVKF_SANITIZE AND name IN_LIST UAVKF_O1_TESTS)
    target_compile_options(${name} PRIVATE -O1)
  endif()
  if(NOT name IN_LIST UAVKF_NO_PCH_TESTS)
    if(UAVKF_SANITIZE AND name IN_LIST UAVKF_O1_TESTS)
      target_precompile_headers(${name} REUSE_FROM uavkf_test_pch_o1)
    else()
      target_precompile_headers(${name} REUSE_FROM uavkf_test_pch)
    endif()
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endfunction()

uavkf_test(test_manifold core/test_manifold.cpp)
uavkf_test(test_numerics core/test_numerics.cpp)
uavkf_test(test_jacobian core/test_jacobian.cpp)
uavkf_test(test_filter_equivalence filters/test_filter_equivalence.cpp)
uavkf_test(test_filter_properties filters/test_filter_properties.cpp)
uavkf_test(test_riccati filters/test_riccati.cpp)
uavkf_test(test_smoothers filters/test_smoothers.cpp)
uavkf_test(test_consistency filters/test_consistency.cpp)
uavkf_test(test_bad_input filters/test_bad_input.cpp)
uavkf_test(test_manifold_filters filters/test_manifold_filters.cpp)
uavkf_test(test_guaranteed_cost_kf filters/test_guaranteed_cost_kf.cpp)
uavkf_test(test_robust_policies filters/test_robust_policies.cpp)
uavkf_test(test_adaptive_noise filters/test_adaptive_noise.cpp)
uavkf_test(test_quadrotor sim/test_quadrotor.cpp)
uavkf_test(test_flight_controller sim/test_flight_controller.cpp)
uavkf_test(test_imu sim/test_imu.cpp)
uavkf_test(test_simulator sim/test_simulator.cpp)
uavkf_test(test_faults sim/test_faults.cpp)
uavkf_test(test_aiding_sensors sim/test_aiding_sensors.cpp)
uavkf_test(test_battery sim/test_battery.cpp)
uavkf_test(test_wind sim/test_wind.cpp)
uavkf_test(test_kalman_ahrs nav/test_kalman_ahrs.cpp)
uavkf_test(test_ins_ekf nav/test_ins_ekf.cpp)
uavkf_test(test_ins_mag_wind nav/test_ins_mag_wind.cpp)
uavkf_test(test_heading_alignment nav/test_heading_alignment.cpp)
uavkf_test(test_fusion_horizon nav/test_fusion_horizon.cpp)
uavkf_test(test_altitude_kf nav/test_altitude_kf.cpp)
uavkf_test(test_flight_log_csv io/test_flight_log_csv.cpp)
# PX4 logs beside the project, in ../shared/data (pyulog's test logs, PX4 ecl's replay CSV);
# the tests that need them skip without them.
uavkf_test(test_ulog io/test_ulog.cpp)
target_compile_definitions(test_ulog PRIVATE UAVKF_PX4_ULOG_DIR="${PROJECT_SOURCE_DIR}/../shared/data/px4_ulog")
uavkf_test(test_px4_replay_csv io/test_px4_replay_csv.cpp)
uavkf_test(test_ins_replay nav/test_ins_replay.cpp)
foreach(t test_px4_replay_csv test_ins_replay test_altitude_kf)
  target_compile_definitions(${t} PRIVATE
    UAVKF_PX4_REPLAY_DIR="${PROJECT_SOURCE_DIR}/../shared/data/px4_replay_optical_flow")
endforeach()
uavkf_test(test_scenario scenario/test_scenario.cpp)
target_link_libraries(test_scenario PRIVATE uavkf_scenario)
target_compile_definitions(test_scenario PRIVATE UAVKF_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
uavkf_test(test_imm filters/test_imm.cpp)

# Its own binary: it replaces the global operator new to count allocations.
uavkf_test(test_no_allocation filters/test_no_allocation.cpp)

# Attitude baselines and the BROAD dataset. The data sits beside the project, in
# ../shared/data/broad (github.com/dlaidig/broad); the tests that need it skip without it.
# test_complementary_filters replaces the global operator new (its own binary).
find_package(nlohmann_json 3 REQUIRED)
uavkf_test(test_attitude_error eval/test_attitude_error.cpp)
uavkf_test(test_consistency_metrics eval/test_consistency_metrics.cpp)
uavkf_test(test_tracking_monte_carlo eval/test_tracking_monte_carlo.cpp)
uavkf_test(test_complementary_filters nav/test_complementary_filters.cpp)
uavkf_test(test_broad_reader io/test_broad_reader.cpp)
target_link_libraries(test_broad_reader PRIVATE HDF5::HDF5)  # writes its own small files
uavkf_test(test_broad_baselines nav/test_broad_baselines.cpp)
target_link_libraries(test_broad_baselines PRIVATE nlohmann_json::nlohmann_json)
foreach(t test_broad_reader test_broad_baselines)
  target_compile_definitions(${t} PRIVATE UAVKF_BROAD_DIR="${PROJECT_SOURCE_DIR}/../shared/data/broad")
endforeach()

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
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
                 "-DCONSUMER_FLAGS=${UAVKF_CONSUMER_FLAGS}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 600)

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
  add_test(NAME cli_compare_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${UAVKF_COMPARE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_demo)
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
  uavkf_cli_test(cli_replay_missing_log 2 "" replay ${CMAKE_CURRENT_BINARY_DIR}/no_such_log.ulg)
  uavkf_cli_test(cli_replay_not_a_ulog 1 "" replay ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_scenario.toml)
  set(UAVKF_PX4_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
  if(IS_DIRECTORY ${UAVKF_PX4_DATA}/px4_ulog AND IS_DIRECTORY ${UAVKF_PX4_DATA}/px4_replay_optical_flow)
    uavkf_cli_test(cli_replay_ulog_without_gnss 0 "missing: [^\n]*no GNSS.*against PX4's onboard estimate: attitude"
                   replay ${UAVKF_PX4_DATA}/px4_ulog/sample.ulg)
    uavkf_cli_test(cli_replay_csv_json 0 "\"first_gnss_fix_s\": 20[0-9].*\"gnss position\": \\{[^}]*\"accepted\": [1-9]"
                   replay ${UAVKF_PX4_DATA}/px4_replay_optical_flow --json)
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
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                    OUTPUT_VARIABLE UAVKF_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                    OUTPUT_VARIABLE UAVKF_LIBSTDCXX OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND UAVKF_PYTEST_ENV "LD_PRELOAD=${UAVKF_LIBASAN}:${UAVKF_LIBSTDCXX}" "ASAN_OPTIONS=detect_leaks=0")
  endif()
  # The main job (`make demo`): every estimator, the comparison printed, the report written.
  add_test(NAME cli_demo
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:uavkf_cli>
                   "-DARGS=demo;-o;${CMAKE_CURRENT_BINARY_DIR}/cli_demo;--no-progress"
                   -DEXPECTED=0
                   "-DMATCH=== linear tracking.*== outliers.*Huber-KF.*== wrong measurement noise.*AUKF.*== uncertain parameters.*GuaranteedCost-KF.*== attitude on a figure-eight.*madgwick.*== INS with GNSS spikes.*Gated-Adaptive-EKF.*report written to .*report.html"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
  set_tests_properties(cli_demo PROPERTIES ENVIRONMENT "${UAVKF_PYTEST_ENV}" TIMEOUT 600 DEPENDS cli_compare_clean)
  foreach(t filters sim_nav readers report)
    add_test(NAME python_${t}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests/test_${t}.py)
    set_tests_properties(python_${t} PROPERTIES ENVIRONMENT "${UAVKF_PYTEST_ENV}" TIMEOUT 600)
  endforeach()
endif()

# The README's worked example runs and gates its outlier.
if(TARGET example_range_bearing_tracking)
  add_test(NAME example_range_bearing_tracking COMMAND ${CMAKE_COMMAND}
           -DEXE=$<TARGET_FILE:example_range_bearing_tracking> -DEXPECTED=0
           "-DMATCH=step 25: gated out[^\n]*\nposition"
           -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_exit.cmake)
endif()
