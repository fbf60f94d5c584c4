# Runs EXE with the ;-list ARGS and checks its exit code is EXPECTED and, if given, that its
# standard output matches the regular expression MATCH (and its standard error ERROR_MATCH).
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc STREQUAL EXPECTED)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECTED}: ${EXE} ${ARGS}\n${out}\n${err}")
endif()
if(DEFINED MATCH AND NOT out MATCHES "${MATCH}")
  message(FATAL_ERROR "output does not match '${MATCH}':\n${out}")
endif()
if(DEFINED ERROR_MATCH AND NOT err MATCHES "${ERROR_MATCH}")
  message(FATAL_ERROR "standard error does not match '${ERROR_MATCH}':\n${err}")
endif()
