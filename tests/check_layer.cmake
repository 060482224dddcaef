# Preprocesses OWN and UPPER with the include path of LAYER (its folder of links and those of
# the layers below it): OWN must be found, UPPER must not.
set(order adaptune_core adaptune_evaluators adaptune_tuner adaptune_report adaptune)
list(FIND order ${LAYER} top)
set(flags -I${GENERATED})
foreach(i RANGE 0 ${top})
  list(GET order ${i} l)
  list(APPEND flags -I${LAYERS}/${l})
endforeach()
foreach(dir ${SYSTEM})
  list(APPEND flags -isystem ${dir})
endforeach()
foreach(header OWN UPPER)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/layer_${LAYER}_${header}.cc "#include \"${${header}}\"\n")
  execute_process(COMMAND ${CXX} -std=c++20 -E ${flags}
                          ${CMAKE_CURRENT_BINARY_DIR}/layer_${LAYER}_${header}.cc
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(header STREQUAL "OWN" AND NOT rc EQUAL 0)
    message(FATAL_ERROR "${LAYER}: its own ${OWN} is not found:\n${err}")
  endif()
  if(header STREQUAL "UPPER")
    if(rc EQUAL 0)
      message(FATAL_ERROR "${LAYER}: the upper layer's ${UPPER} is visible")
    endif()
    string(FIND "${err}" "${UPPER}: No such file" found)  # GCC
    if(found EQUAL -1)
      string(FIND "${err}" "'${UPPER}' file not found" found)  # Clang
    endif()
    if(found EQUAL -1)
      message(FATAL_ERROR "${LAYER}: ${UPPER} failed for another reason:\n${err}")
    endif()
  endif()
endforeach()
message(STATUS "${LAYER}: ${OWN} found, ${UPPER} not visible")
