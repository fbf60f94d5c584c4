# The uavkf command-line tool (DESIGN.md, "The command-line tool").
find_package(CLI11 CONFIG REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

find_package(Threads REQUIRED)

# The demo suite is compiled into the tool (`uavkf demo` needs no file).
file(READ ${PROJECT_SOURCE_DIR}/suites/demo.toml UAVKF_DEMO_SUITE)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/suites/demo.toml)
configure_file(demo_suite.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/demo_suite.hpp @ONLY)

add_executable(uavkf_cli
  main.cpp
  attitude_bench_command.cpp
  attitude_estimators.cpp
  campaign.cpp
  compare_command.cpp
  flight_cases.cpp
  replay_command.cpp
  report_command.cpp
  simulate_command.cpp
  suite.cpp
  tracking_cases.cpp)
set_target_properties(uavkf_cli PROPERTIES OUTPUT_NAME uavkf)
target_include_directories(uavkf_cli PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_compile_definitions(uavkf_cli PRIVATE
  UAVKF_PYTHON_EXECUTABLE="${Python3_EXECUTABLE}"
  UAVKF_PYTHON_INSTALL_SUBDIR="${UAVKF_PYTHON_INSTALL_DIR}")
target_link_libraries(uavkf_cli PRIVATE
  uavkf::uavkf uavkf_scenario tomlplusplus::tomlplusplus CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
  Threads::Threads)
install(TARGETS uavkf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# In the sanitized build the tool stays at -O0 like the tests: its tests run short campaigns,
# and the heavy parts (simulator, INS) are the library's optimised code. The attitude
# estimators are the exception: `attitude-bench` runs them over the whole BROAD dataset.
if(UAVKF_SANITIZE)
  set_source_files_properties(attitude_estimators.cpp PROPERTIES COMPILE_OPTIONS -O1)
endif()
