# Runs PROG with ARGS ('|'-separated) and checks its exit code and stderr
# (ctest's own regex properties cannot check both):
#   cmake -DPROG=... -DARGS="a|b" -DEXPECT_CODE=2 -DEXPECT_STDERR=regex -P expect_exit.cmake
string(REPLACE "|" ";" args "${ARGS}")
execute_process(COMMAND ${PROG} ${args} RESULT_VARIABLE code OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT code STREQUAL EXPECT_CODE)
  message(FATAL_ERROR "exit code ${code}, expected ${EXPECT_CODE}; stderr:\n${err}")
endif()
if(NOT err MATCHES "${EXPECT_STDERR}")
  message(FATAL_ERROR "stderr does not match '${EXPECT_STDERR}':\n${err}")
endif()
message(STATUS "exit code ${code} as expected; stderr:\n${err}")
