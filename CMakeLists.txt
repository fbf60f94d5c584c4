cmake_minimum_required(VERSION 3.25)
project(uavkf VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Kalman filtering for unmanned aerial vehicles")

set(UAVKF_TOP_LEVEL ${PROJECT_IS_TOP_LEVEL})
option(UAVKF_BUILD_TESTS "Build the test suite" ${UAVKF_TOP_LEVEL})
option(UAVKF_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${UAVKF_TOP_LEVEL})
option(UAVKF_BUILD_APPS "Build the uavkf command-line tool" ${UAVKF_TOP_LEVEL})
option(UAVKF_BUILD_EXAMPLES "Build the example programs" ${UAVKF_TOP_LEVEL})
option(UAVKF_BUILD_PYTHON "Build the Python module (pybind11, numpy) and the report" ${UAVKF_TOP_LEVEL})
option(UAVKF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(UAVKF_FUZZ "Build the readers' libFuzzer targets and run them in ctest (clang, with the tests)" OFF)

if(UAVKF_TOP_LEVEL)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release)
  endif()
  # -O3 (CMake's default), chosen by measurement: GCC 12 at -O2 leaves Eigen's small fixed-size
  # product loops as calls inside a filter step; -O3 inlines them, 15–35% faster per KF step
  # at n = 4..6 (../shared/perf side by side: 272 against 232 ns at n = 6). -march=native is
  # left to the user (CMAKE_CXX_FLAGS), for a binary that runs on the machine it was built on.
  set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
  add_compile_options(-Wall -Wextra -Wpedantic)
  # GCC 12 at -O3 reports std::string's own memcpy as overlapping (GCC bug 105329, a false
  # -Wrestrict in char_traits.h): silenced for that compiler and build type only.
  add_compile_options($<$<AND:$<CXX_COMPILER_ID:GNU>,$<CONFIG:Release>>:-Wno-restrict>)
  if(UAVKF_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # GCC 12's -Wmaybe-uninitialized misfires on Eigen expressions under ASan at -O1.
      add_compile_options(-Wno-maybe-uninitialized)
    endif()
    add_link_options(-fsanitize=address,undefined)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      # Clang links its runtime statically into executables by default; the Python module's
      # tests preload the shared one into the interpreter, and a tool started from there would
      # then hold two. Every binary takes the shared runtime, found through its rpath.
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-${CMAKE_SYSTEM_PROCESSOR}.so
                      OUTPUT_VARIABLE UAVKF_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
      get_filename_component(UAVKF_ASAN_RUNTIME_DIR ${UAVKF_ASAN_RUNTIME} DIRECTORY)
      add_link_options(-shared-libsan LINKER:-rpath,${UAVKF_ASAN_RUNTIME_DIR})
    endif()
  endif()
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# --- the library, in layers (dependencies point down only) ----------------------
#   uavkf::core  core/, filters/, models/ — header-only, needs Eigen alone (INTERFACE)
#   uavkf::data  data/: the FlightLog and its sample types (INTERFACE, on core)
#   uavkf::eval  eval/: error metrics on data
#   uavkf::nav   nav/: attitude, INS, fusion horizon (on core and data)
#   uavkf::sim   sim/: quadrotor, sensors, wind, faults (on data; knows no filter)
#   uavkf::io    io/: readers and writers — the only one that needs HDF5 (BROAD)
#   uavkf::sysid sysid/: system identification (on core and data; knows no simulator)
#   uavkf::fdi   fdi/: residual tests, their monitor, the redundant-IMU bank, rotor effectiveness (on nav)
#   uavkf::control control/: DARE/LQR, sliding mode, wind feed-forward, the estimator in the loop,
#                fault-tolerant flight (on sim, nav and fdi: it closes the simulator's loop)
#   uavkf::uavkf all of them
set(UAVKF_COMPONENTS core data eval nav sim io sysid fdi control)
add_library(uavkf_core INTERFACE)
target_compile_features(uavkf_core INTERFACE cxx_std_20)
target_include_directories(uavkf_core INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(uavkf_core INTERFACE Eigen3::Eigen)
add_library(uavkf_data INTERFACE)
target_link_libraries(uavkf_data INTERFACE uavkf_core)

function(uavkf_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;DEPENDS" ${ARGN})
  add_library(uavkf_${name} STATIC ${L_SOURCES})
  target_link_libraries(uavkf_${name} PUBLIC ${L_DEPENDS})
  # Four sources a translation unit (a unity build): a layer's sources instantiate the same
  # templates (the four INS filters share the core and the mechanisation: 64 CPU-s together
  # against 147 one by one under the sanitizer flags).
  set_target_properties(uavkf_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  if(UAVKF_SANITIZE AND name MATCHES "^(sim|nav|io|sysid|fdi|control)$")
    # The sanitizer build runs at -O0; the simulator, the log readers, the INS filters, the
    # replay and the identification runs are what the flight and real-data tests spend their
    # time in (and the redundant-IMU bank's filters, fdi), so they alone are optimised there
    # (minutes saved under ASan).
    target_compile_options(uavkf_${name} PRIVATE -O1)
  endif()
endfunction()
if(UAVKF_SANITIZE)
  # The rotor-effectiveness estimators run for a second in the tests at -O0, and their EKF and
  # two-stage KF instantiations take 21 s to compile at -O1.
  set_source_files_properties(src/fdi/rotor_effectiveness.cpp PROPERTIES COMPILE_OPTIONS -O0)
endif()
uavkf_layer(eval DEPENDS uavkf_data SOURCES
  src/eval/allan_deviation.cpp
  src/eval/attitude_error.cpp
  src/eval/estimator_family.cpp
  src/eval/monte_carlo_average.cpp
  src/eval/run_aggregates.cpp
  src/eval/run_consistency.cpp
  src/eval/verdict.cpp)
uavkf_layer(nav DEPENDS uavkf_data SOURCES
  src/nav/ins_filter_ekf.cpp
  src/nav/ins_filter_mag_wind_ekf.cpp
  src/nav/ins_filter_mag_wind_ukf.cpp
  src/nav/ins_filter_ukf.cpp
  src/nav/ins_replay.cpp
  src/nav/ins_smoother.cpp
  src/nav/kalman_ahrs.cpp)
uavkf_layer(sim DEPENDS uavkf_data SOURCES
  src/sim/battery.cpp
  src/sim/faults.cpp
  src/sim/fixed_wing_short_period.cpp
  src/sim/flight_controller.cpp
  src/sim/imu.cpp
  src/sim/optical_flow.cpp
  src/sim/quadrotor.cpp
  src/sim/range_finder.cpp
  src/sim/sensors.cpp
  src/sim/simulator.cpp
  src/sim/trajectory.cpp
  src/sim/uwb.cpp
  src/sim/wind.cpp)
uavkf_layer(io DEPENDS uavkf_data SOURCES
  src/io/broad.cpp
  src/io/flight_log_csv.cpp
  src/io/input_file.cpp
  src/io/px4_log.cpp
  src/io/csv_table.cpp
  src/io/px4_replay_csv.cpp
  src/io/thrust_stand_csv.cpp
  src/io/ulog.cpp)
# HDF5 stays out of the headers; the static library still needs it at link time, so the
# package finds it with the io component (cmake/uavkfConfig.cmake.in).
enable_language(C)  # FindHDF5 probes its C library with a C compile
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(uavkf_io PRIVATE HDF5::HDF5)
uavkf_layer(sysid DEPENDS uavkf_data SOURCES
  src/sysid/battery_soc.cpp
  src/sysid/quadrotor_identification.cpp
  src/sysid/short_period_identification.cpp)
uavkf_layer(fdi DEPENDS uavkf_data uavkf_nav SOURCES
  src/fdi/redundant_imu_bank.cpp
  src/fdi/residual_monitor.cpp
  src/fdi/rotor_effectiveness.cpp)
uavkf_layer(control DEPENDS uavkf_data uavkf_eval uavkf_sim uavkf_nav uavkf_fdi SOURCES
  src/control/closed_loop_run.cpp
  src/control/estimator_feedback.cpp
  src/control/fault_tolerant.cpp
  src/control/hover_lqr.cpp
  src/control/sliding_mode.cpp
  src/control/wind_feed_forward.cpp)
add_library(uavkf INTERFACE)
target_link_libraries(uavkf INTERFACE uavkf_core uavkf_data uavkf_eval uavkf_nav uavkf_sim uavkf_io uavkf_sysid
                                      uavkf_fdi uavkf_control)
foreach(c ${UAVKF_COMPONENTS})
  set_target_properties(uavkf_${c} PROPERTIES EXPORT_NAME ${c})
  add_library(uavkf::${c} ALIAS uavkf_${c})
endforeach()
set_target_properties(uavkf PROPERTIES EXPORT_NAME uavkf)
add_library(uavkf::uavkf ALIAS uavkf)

# --- install and exported package ---------------------------------------------
# One export set per component, so that find_package(uavkf COMPONENTS core) loads (and
# needs) only what core needs.
include(CMakePackageConfigHelpers)
set(UAVKF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/uavkf)
foreach(c ${UAVKF_COMPONENTS})
  install(TARGETS uavkf_${c} EXPORT uavkf_${c}Targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT uavkf_${c}Targets NAMESPACE uavkf:: DESTINATION ${UAVKF_CMAKE_DIR})
endforeach()
install(TARGETS uavkf EXPORT uavkf_allTargets)
install(EXPORT uavkf_allTargets NAMESPACE uavkf:: DESTINATION ${UAVKF_CMAKE_DIR})
install(DIRECTORY include/uavkf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
configure_package_config_file(cmake/uavkfConfig.cmake.in
  ${PROJECT_BINARY_DIR}/uavkfConfig.cmake INSTALL_DESTINATION ${UAVKF_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/uavkfConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/uavkfConfig.cmake
              ${PROJECT_BINARY_DIR}/uavkfConfigVersion.cmake
        DESTINATION ${UAVKF_CMAKE_DIR})

# Scenario files and identification configs (TOML) and the identification runs, for the tool,
# the Python module and the tests: internal, not installed, so the installed package has no
# TOML dependency.
find_package(tomlplusplus REQUIRED)
add_library(uavkf_scenario STATIC
  src/scenario/identification_config.cpp
  src/scenario/identification_run.cpp
  src/scenario/scenario.cpp)
target_include_directories(uavkf_scenario PUBLIC ${PROJECT_SOURCE_DIR}/src/scenario/include)  # its headers only
target_link_libraries(uavkf_scenario PUBLIC uavkf PRIVATE tomlplusplus::tomlplusplus)
set_target_properties(uavkf_scenario PROPERTIES POSITION_INDEPENDENT_CODE ON)  # linked into the Python module

if(UAVKF_BUILD_PYTHON OR UAVKF_BUILD_APPS)
  # Debian's interpreter, which has numpy and matplotlib (the first python3 on PATH may be
  # another one): the module is built for it and the tool runs the report with it.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  # Where the package is installed: the interpreter's site folder for the prefix
  # (/usr/local/lib/python3.11/dist-packages on Debian), relative to the prefix.
  set(UAVKF_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
      CACHE STRING "Install folder of the uavkf Python package, relative to the prefix")
endif()
if(UAVKF_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(UAVKF_BUILD_APPS)
  add_subdirectory(apps/uavkf)
endif()
if(UAVKF_BUILD_EXAMPLES)
  add_executable(example_range_bearing_tracking examples/range_bearing_tracking.cpp)
  target_link_libraries(example_range_bearing_tracking PRIVATE uavkf::uavkf)
endif()
if(UAVKF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  if(UAVKF_FUZZ)
    add_subdirectory(fuzz)
  endif()
endif()
if(UAVKF_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
