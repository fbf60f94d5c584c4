# Runs one libFuzzer target (ctest's fuzz_NAME): -DEXE, -DWORK (the corpus it adds to),
# -DSEEDS (;-list of seed folders), -DMAX_LEN, -DSECONDS (the environment's UAVKF_FUZZ_SECONDS,
# when set, wins: `make fuzz` runs longer on the same build).
if(DEFINED ENV{UAVKF_FUZZ_SECONDS})
  set(SECONDS $ENV{UAVKF_FUZZ_SECONDS})
endif()
file(MAKE_DIRECTORY ${WORK})
# A single allocation beyond 256 MB is a finding: no input of at most MAX_LEN bytes needs it.
execute_process(COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
                        ${EXE} ${WORK} ${SEEDS} -max_total_time=${SECONDS} -max_len=${MAX_LEN}
                        -malloc_limit_mb=256 -rss_limit_mb=1536 -timeout=10 -print_final_stats=1
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCH "stat::number_of_executed_units: *[0-9]+" runs "${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${EXE} failed (${rc}): the input is saved as crash-*/leak-*/oom-*/timeout-* in the "
                      "working folder; add it to fuzz/corpus/<target>/ as a regression input.\n${err}")
endif()
message(STATUS "${runs} in ${SECONDS} s, no finding")
