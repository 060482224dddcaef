find_package(GTest REQUIRED)
include(GoogleTest)
# The tests see every layer (through the library targets) and their own folder.
adaptune_layer(tests tests)
# tests/ mirrors the source folders; every *_test.cc becomes one GoogleTest executable.
file(GLOB_RECURSE ADAPTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src ${ADAPTUNE_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE adaptune_report GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${ADAPTUNE_LAYERS}/tests)
  target_compile_definitions(${name} PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
                                             ADAPTUNE_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")
  add_dependencies(${name} adaptune)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# The layers are enforced by the include paths: preprocessing with a layer's include path, its
# own headers are found and an upper layer's are not (a compile error in a real build).
foreach(pair "adaptune_core;adaptune/src/plant.h;adaptune/evaluators/step_metrics.h"
             "adaptune_evaluators;adaptune/evaluators/step_metrics.h;adaptune/tuner/tune.h"
             "adaptune_tuner;adaptune/tuner/tune.h;adaptune/report/output.h"
             "adaptune_report;adaptune/report/output.h;app/common.h")
  list(GET pair 0 layer)
  list(GET pair 1 own)
  list(GET pair 2 upper)
  add_test(NAME Layers.${layer}.SeesItsOwnHeadersNotTheLayerAbove
           COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DLAYERS=${ADAPTUNE_LAYERS}
                   -DLAYER=${layer} -DOWN=${own} -DUPPER=${upper}
                   "-DSYSTEM=$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>"
                   -DGENERATED=${CMAKE_BINARY_DIR}/generated -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_layer.cmake)
endforeach()

# The program version's git commit follows the source tree at every build (cmake/version.cmake;
# git found by the top-level CMakeLists.txt).
if(GIT_FOUND)
  add_test(NAME Version.HeaderFollowsTheCommitOfTheSourceTree
           COMMAND ${CMAKE_COMMAND} -DSCRIPT=${CMAKE_SOURCE_DIR}/cmake/version.cmake
                   -DGIT=${GIT_EXECUTABLE}
                   -DTEMPLATE=${CMAKE_SOURCE_DIR}/src/version.h.in
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/version-test -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/version_script.cmake)
endif()

# The installed package, used as a user's project would (tests/consumer/run.cmake): install into
# a temporary prefix, build and run tests/consumer against it with find_package(adaptune) and
# with pkg-config, run the installed adaptune from an empty directory. Not in the sanitizer
# build: its libraries need the sanitizer runtime, which a consumer does not link.
if(NOT ADAPTUNE_SANITIZE)
  add_test(NAME Package.ConsumerBuildsAgainstTheInstalledTree
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package-test -DCXX=${CMAKE_CXX_COMPILER}
                   -DGENERATOR=${CMAKE_GENERATOR} -DBINDIR=${CMAKE_INSTALL_BINDIR}
                   -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR}
                   -DDATADIR=${CMAKE_INSTALL_DATADIR} -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(Package.ConsumerBuildsAgainstTheInstalledTree PROPERTIES TIMEOUT 600
                       RESOURCE_LOCK adaptune_install)
endif()

# The MPI build's tests: mpirun on localhost, oversubscribed (tests/mpi/mpi_test.sh).
if(ADAPTUNE_WITH_MPI)
  foreach(case map montecarlo tune pareto killed refused)
    add_test(NAME Mpi.${case}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/mpi_test.sh $<TARGET_FILE:adaptune>
                     ${MPIEXEC_EXECUTABLE} ${CMAKE_SOURCE_DIR}/configs/paper.json ${case})
    set_tests_properties(Mpi.${case} PROPERTIES TIMEOUT 600)
  endforeach()
endif()
