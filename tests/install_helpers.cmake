# Helpers of the scripts that test the installed tree (tests/consumer/run.cmake,
# tests/python/installed.cmake), included by them; both set WORK, their scratch folder.
#   run(COMMAND ... [WORKING_DIRECTORY DIR] [OUTPUT VAR] [ERROR VAR]): runs the command (in WORK
#     unless DIR is given) and stops the test with its output if it fails.
#   require_file(PATH): stops the test if PATH was not installed.
function(run)
  cmake_parse_arguments(R "" "WORKING_DIRECTORY;OUTPUT;ERROR" "COMMAND" ${ARGN})
  if(NOT R_WORKING_DIRECTORY)
    set(R_WORKING_DIRECTORY ${WORK})
  endif()
  execute_process(COMMAND ${R_COMMAND} WORKING_DIRECTORY ${R_WORKING_DIRECTORY}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${R_COMMAND}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n--- stdout\n${out}\n--- stderr\n${err}")
  endif()
  if(R_OUTPUT)
    set(${R_OUTPUT} "${out}" PARENT_SCOPE)
  endif()
  if(R_ERROR)
    set(${R_ERROR} "${err}" PARENT_SCOPE)
  endif()
endfunction()

function(require_file path)
  if(NOT EXISTS ${path})
    message(FATAL_ERROR "missing after install: ${path}")
  endif()
endfunction()
