# Runs one command and checks its exit code and output, for CLI tests:
#   cmake -DCMD="a;b;c" -DEXPECT_RC=1 -DEXPECT_REGEX="..." [-DREJECT_REGEX="..."] [-DWORKDIR=dir] -P ExpectOutput.cmake
# EXPECT_REGEX may also be read from a file with -DEXPECT_FILE=path (first line).
# -DABSENT=path fails the test if the command left that path (relative to
# WORKDIR) behind: a refused job writes no output folder.
# -DALSO_FILE=path appends that file (relative to WORKDIR), as the command
# left it, to the output matched: for outputs such as summary.json.
if(DEFINED EXPECT_FILE)
  file(STRINGS "${EXPECT_FILE}" lines LIMIT_COUNT 1)
  list(GET lines 0 EXPECT_REGEX)
endif()
if(NOT DEFINED WORKDIR)
  set(WORKDIR ".")
endif()
if(DEFINED ABSENT)
  file(REMOVE_RECURSE "${WORKDIR}/${ABSENT}")
endif()
execute_process(COMMAND ${CMD} WORKING_DIRECTORY "${WORKDIR}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(DEFINED ABSENT AND EXISTS "${WORKDIR}/${ABSENT}")
  message(FATAL_ERROR "the command left ${ABSENT} behind")
endif()
set(all "${out}${err}")
if(DEFINED ALSO_FILE)
  file(READ "${WORKDIR}/${ALSO_FILE}" also)
  string(APPEND all "\n${also}")
endif()
message("${all}")
if(NOT "${rc}" STREQUAL "${EXPECT_RC}")
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}")
endif()
if(DEFINED EXPECT_REGEX AND NOT all MATCHES "${EXPECT_REGEX}")
  message(FATAL_ERROR "output does not match: ${EXPECT_REGEX}")
endif()
if(DEFINED REJECT_REGEX AND all MATCHES "${REJECT_REGEX}")
  message(FATAL_ERROR "output matches what it must not: ${REJECT_REGEX}")
endif()
