# ctest Package.*: installs the build tree into a fresh prefix and uses it as a user would.
#   1. cmake --install BUILD_DIR --prefix WORK/prefix puts every part where the package says;
#   2. no installed CMake or pkg-config file names the source or the build tree;
#   3. the consumer project (tests/consumer) configures with find_package(adaptune), builds and
#      runs, and its L1 cost J equals the installed `adaptune cost`'s bit for bit; its own
#      src/config.h, first on its include path, is neither taken for adaptune's nor hidden;
#   4. the installed adaptune, started in an empty directory without --config, simulates the
#      installed paper case and says on stderr which file it used;
#   5. the consumer compiles and links from `pkg-config --cflags --libs adaptune` alone;
#   6. adaptune configures with BUILD_TESTING=OFF and GoogleTest made unfindable (the tool and
#      the libraries need no GoogleTest).
#   7. every relative link of the installed documents (share/doc/adaptune/**/*.md) resolves in
#      the installed tree.
# Arguments (-D): BUILD_DIR SOURCE_DIR WORK CXX GENERATOR BINDIR LIBDIR INCLUDEDIR DATADIR.
cmake_minimum_required(VERSION 3.20)

include(${CMAKE_CURRENT_LIST_DIR}/../install_helpers.cmake)

set(prefix ${WORK}/prefix)
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/cwd)

# 1. The install.
run(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} OUTPUT install_log)
foreach(f ${INCLUDEDIR}/adaptune/version.h ${INCLUDEDIR}/adaptune/src/config.h
          ${INCLUDEDIR}/adaptune/src/controllers/registry.h
          ${INCLUDEDIR}/adaptune/evaluators/tracking_cost.h ${INCLUDEDIR}/adaptune/tuner/tune.h
          ${INCLUDEDIR}/adaptune/report/output.h ${LIBDIR}/libadaptune_core.a
          ${LIBDIR}/libadaptune_evaluators.a ${LIBDIR}/libadaptune_tuner.a
          ${LIBDIR}/libadaptune_report.a ${BINDIR}/adaptune
          ${LIBDIR}/cmake/adaptune/adaptuneConfig.cmake
          ${LIBDIR}/cmake/adaptune/adaptuneConfigVersion.cmake
          ${LIBDIR}/cmake/adaptune/adaptuneTargets.cmake ${LIBDIR}/pkgconfig/adaptune.pc
          ${DATADIR}/adaptune/configs/paper.json ${DATADIR}/doc/adaptune/LICENSE)
  require_file(${prefix}/${f})
endforeach()
file(GLOB_RECURSE sources ${prefix}/${INCLUDEDIR}/adaptune/*.cc)
if(sources)
  message(FATAL_ERROR "sources installed as headers: ${sources}")
endif()

# 2. Nothing installed points back into the checkout or the build.
file(GLOB_RECURSE package_files ${prefix}/${LIBDIR}/cmake/adaptune/*.cmake
     ${prefix}/${LIBDIR}/pkgconfig/adaptune.pc)
foreach(f ${package_files})
  file(READ ${f} text)
  foreach(tree ${SOURCE_DIR} ${BUILD_DIR})
    string(FIND "${text}" "${tree}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "${f} names ${tree}: the installed package must stand alone")
    endif()
  endforeach()
endforeach()

# 3. The consumer project, found through find_package(adaptune) only.
run(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/consumer -B ${WORK}/consumer -G ${GENERATOR}
            -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run(COMMAND ${CMAKE_COMMAND} --build ${WORK}/consumer)
run(COMMAND ${WORK}/consumer/consumer ${WORK}/consumer_out OUTPUT consumer_says)
message(STATUS "consumer: ${consumer_says}")
run(COMMAND ${prefix}/${BINDIR}/adaptune cost --controller l1 --out ${WORK}/cli_cost
    WORKING_DIRECTORY ${WORK}/cwd)
file(READ ${WORK}/consumer_out/cost.json consumer_json)
file(READ ${WORK}/cli_cost/cost.json cli_json)
string(JSON consumer_J GET "${consumer_json}" J)
string(JSON cli_J GET "${cli_json}" J)
if(NOT consumer_J STREQUAL cli_J)
  message(FATAL_ERROR "the consumer's J = ${consumer_J}, the installed adaptune's = ${cli_J}")
endif()
string(JSON consumer_cfg GET "${consumer_json}" provenance config)
string(JSON cli_cfg GET "${cli_json}" provenance config)
string(JSON same EQUAL "${consumer_cfg}" "${cli_cfg}")
if(NOT same)
  message(FATAL_ERROR "the consumer and the installed adaptune resolved different cases")
endif()

# 4. The installed adaptune from an unrelated directory, without --config.
run(COMMAND ${prefix}/${BINDIR}/adaptune simulate --out r WORKING_DIRECTORY ${WORK}/cwd
    ERROR said)
require_file(${WORK}/cwd/r/summary.json)
require_file(${WORK}/cwd/r/timeseries.csv)
string(FIND "${said}" "${prefix}/${DATADIR}/adaptune/configs/paper.json" at)
if(at EQUAL -1)
  message(FATAL_ERROR "adaptune simulate did not name the installed paper.json on stderr:\n${said}")
endif()

# 5. pkg-config alone.
find_program(PKG_CONFIG NAMES pkg-config pkgconf)
if(PKG_CONFIG)
  set(ENV{PKG_CONFIG_PATH} ${prefix}/${LIBDIR}/pkgconfig)
  run(COMMAND ${PKG_CONFIG} --cflags --libs adaptune OUTPUT flags)
  string(STRIP "${flags}" flags)
  separate_arguments(flags UNIX_COMMAND "${flags}")
  set(case "${prefix}/${DATADIR}/adaptune/configs/paper.json")
  run(COMMAND ${CXX} -std=c++20 -O1 -DADAPTUNE_CASE="${case}" -I${SOURCE_DIR}/tests/consumer
              ${SOURCE_DIR}/tests/consumer/main.cc ${flags} -o ${WORK}/pc_consumer)
  run(COMMAND ${WORK}/pc_consumer ${WORK}/pc_out)
  file(READ ${WORK}/pc_out/cost.json pc_json)
  string(JSON pc_J GET "${pc_json}" J)
  if(NOT pc_J STREQUAL cli_J)
    message(FATAL_ERROR "the pkg-config consumer's J = ${pc_J}, "
                        "the installed adaptune's = ${cli_J}")
  endif()
else()
  message(FATAL_ERROR "no pkg-config to check adaptune.pc with (scripts/install-deps.sh installs "
                      "pkgconf)")
endif()
# 6. Without tests, GoogleTest is not looked for.
run(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK}/no-tests -G ${GENERATOR}
            -DCMAKE_CXX_COMPILER=${CXX} -DBUILD_TESTING=OFF -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON
    OUTPUT configure_log)
if(EXISTS ${WORK}/no-tests/tests)
  message(FATAL_ERROR "BUILD_TESTING=OFF still configures tests/")
endif()
# 7. The installed documents' relative links ([text](path), without the #anchor) resolve there.
set(docdir ${prefix}/${DATADIR}/doc/adaptune)
require_file(${docdir}/configs/README.md)
file(GLOB_RECURSE documents ${docdir}/*.md)
set(seen_config_link FALSE)
foreach(doc ${documents})
  file(READ ${doc} text)
  get_filename_component(here ${doc} DIRECTORY)
  # Square brackets and semicolons would be list syntax to CMake: replaced before the match.
  string(REPLACE "[" "<" text "${text}")
  string(REPLACE "]" ">" text "${text}")
  string(REPLACE ";" "," text "${text}")
  string(REGEX MATCHALL ">\\([^)]+\\)" targets "${text}")
  foreach(target ${targets})
    string(REGEX REPLACE "^>\\(([^)#]*).*\\)$" "\\1" path "${target}")
    if(path STREQUAL "" OR path MATCHES "^[a-z]+:")
      continue()
    endif()
    if(doc STREQUAL "${docdir}/docs/outputs.md" AND path STREQUAL "../configs/README.md")
      set(seen_config_link TRUE)
    endif()
    if(NOT EXISTS ${here}/${path})
      message(FATAL_ERROR "${doc} links ${path}, which the install does not hold")
    endif()
  endforeach()
endforeach()
if(NOT seen_config_link)
  message(FATAL_ERROR "the scan did not find docs/outputs.md's link to ../configs/README.md "
                      "(the link or the scan is broken)")
endif()
file(REMOVE_RECURSE ${WORK})
