# libFuzzer targets for every reader of user files (clang only): the ULog reader and PX4
# conversion, the flight-log and PX4-replay CSV sets, BROAD's HDF5 trials and the TOML configs
# (scenario, identification, suite). `make test` runs each for a bounded time from its seeds
# (fuzz/corpus/NAME, and the shared real data when present); `make fuzz` runs them longer.
# A crash input found becomes a file of fuzz/corpus/NAME: every later run replays it first.
set(UAVKF_FUZZ_SECONDS 3 CACHE STRING "Seconds each fuzz target runs in ctest")
set(UAVKF_SHARED_DATA ${PROJECT_SOURCE_DIR}/../shared/data)
add_custom_target(uavkf_fuzzers)
add_dependencies(uavkf_test_programs uavkf_fuzzers)

# The readers are built with coverage feedback for the fuzzer (-fsanitize=fuzzer-no-link):
# without it libFuzzer mutates blind.
foreach(lib uavkf_io uavkf_scenario)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

# uavkf_fuzzer(NAME LIBS... [SEEDS dir...] [MAX_LEN bytes])
function(uavkf_fuzzer name)
  cmake_parse_arguments(F "" "MAX_LEN" "LIBS;SEEDS" ${ARGN})
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer -O1)
  # The static sanitizer runtime (libFuzzer pulls libstdc++ in ahead of a shared one).
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer -static-libsan)
  target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS})
  target_compile_definitions(fuzz_${name} PRIVATE UAVKF_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
  add_dependencies(uavkf_fuzzers fuzz_${name})
  set(seeds "")
  foreach(dir ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${F_SEEDS})
    if(IS_DIRECTORY ${dir})
      list(APPEND seeds ${dir})
    endif()
  endforeach()
  # New inputs go to the build folder's corpus; the seeds are only read.
  add_test(NAME fuzz_${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fuzz_${name}> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/corpus_${name}
                   "-DSEEDS=${seeds}" -DMAX_LEN=${F_MAX_LEN} -DSECONDS=${UAVKF_FUZZ_SECONDS}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  set_tests_properties(fuzz_${name} PROPERTIES TIMEOUT 3600 LABELS fuzz)
endfunction()

uavkf_fuzzer(ulog LIBS uavkf::io MAX_LEN 1048576 SEEDS ${UAVKF_SHARED_DATA}/px4_ulog)
uavkf_fuzzer(flight_log_csv LIBS uavkf::io MAX_LEN 65536)
# The shared real flight's CSV set, its files' first lines packed into one seed.
set(UAVKF_PX4_REPLAY_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds_px4_replay_csv)
if(IS_DIRECTORY ${UAVKF_SHARED_DATA}/px4_replay_optical_flow)
  execute_process(COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/pack_csv_set.py
                          ${UAVKF_SHARED_DATA}/px4_replay_optical_flow ${UAVKF_PX4_REPLAY_SEEDS}/shared_flight)
endif()
uavkf_fuzzer(px4_replay_csv LIBS uavkf::io MAX_LEN 65536 SEEDS ${UAVKF_PX4_REPLAY_SEEDS})
uavkf_fuzzer(broad LIBS uavkf::io MAX_LEN 4194304 SEEDS ${UAVKF_SHARED_DATA}/broad)
uavkf_fuzzer(config LIBS uavkf_app MAX_LEN 16384
             SEEDS ${PROJECT_SOURCE_DIR}/scenarios ${PROJECT_SOURCE_DIR}/suites ${PROJECT_SOURCE_DIR}/identify
                   ${PROJECT_SOURCE_DIR}/tests/cli)
