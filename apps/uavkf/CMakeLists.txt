# The uavkf command-line tool (DESIGN.md, "The command-line tool").
find_package(CLI11 CONFIG REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

find_package(Threads REQUIRED)

# The demo suite is compiled into the tool (`uavkf demo` needs no file).
file(READ ${PROJECT_SOURCE_DIR}/suites/demo.toml UAVKF_DEMO_SUITE)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/suites/demo.toml)
configure_file(demo_suite.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/demo_suite.hpp @ONLY)

# The commands and the campaign as a library: the tool is main.cpp on it, and the fuzz
# target of the suite reader (fuzz/) links it too.
add_library(uavkf_app STATIC
  attitude_bench_command.cpp
  attitude_estimators.cpp
  campaign.cpp
  compare_command.cpp
  control_cases.cpp
  fdi_cases.cpp
  fault_tolerant_ins_cases.cpp
  flight_cases.cpp
  identification_cases.cpp
  identify_command.cpp
  ins_residual_tests.cpp
  redundant_imu_cases.cpp
  replay_command.cpp
  report_command.cpp
  rotor_fault_cases.cpp
  simulate_command.cpp
  suite.cpp
  tracking_cases.cpp)
# Four sources a translation unit (a unity build): they share the campaign's, the JSON's and
# the filters' templates; each file's helpers stay in its own namespace.
set_target_properties(uavkf_app PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
target_include_directories(uavkf_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
target_compile_definitions(uavkf_app PRIVATE
  UAVKF_PYTHON_EXECUTABLE="${Python3_EXECUTABLE}"
  UAVKF_PYTHON_INSTALL_SUBDIR="${UAVKF_PYTHON_INSTALL_DIR}")
target_link_libraries(uavkf_app PUBLIC
  uavkf::uavkf uavkf_scenario tomlplusplus::tomlplusplus CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
  Threads::Threads)
add_executable(uavkf_cli main.cpp)
set_target_properties(uavkf_cli PROPERTIES OUTPUT_NAME uavkf)
target_link_libraries(uavkf_cli PRIVATE uavkf_app)
install(TARGETS uavkf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# In the sanitized build the tool is optimised (-O1) whole, like the simulator and the INS it
# runs: the demo's campaigns and the replays are among the longest tests, and one level for
# the executable keeps the linker from giving the library's optimised code the -O0 copy of an
# inline Eigen function.
if(UAVKF_SANITIZE)
  target_compile_options(uavkf_app PRIVATE -O1)
  target_compile_options(uavkf_cli PRIVATE -O1)
endif()
