cmake_minimum_required(VERSION 3.20)
project(adaptune VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# -DADAPTUNE_NATIVE=ON (off by default): every target compiled for the CPU of the building
# machine (-march=native). Not the same bits as the default build: its trajectories differ by
# rounding that grows over a run (scripts/test-native.sh measures by how much, against a
# tolerance; README "Speed"). The default build already runs the single-run kernel for AVX-512
# where the CPU has it (src/loop_kernel.h), with the default build's bits.
option(ADAPTUNE_NATIVE "Compile for this machine's CPU (-march=native; not the default's bits)" OFF)
if(ADAPTUNE_NATIVE)
  add_compile_options(-march=native)
endif()
find_program(CCACHE_PROGRAM ccache)
# Not for a native build (ADAPTUNE_NATIVE, above): ccache keys on the text -march=native, not on
# the CPU it stands for, so a cache kept across machines could hand one CPU's objects to another.
if(CCACHE_PROGRAM AND NOT ADAPTUNE_NATIVE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# No -ffast-math and, by default, no -march=native: results must be bit-identical across machines
# of the same kind and across thread counts. No contraction of a * b + c into a fused
# multiply-add either: the x86-64 baseline has no FMA instructions, but the AVX-512 variants of
# the kernels (function-level targets: the single run's in src/loop_kernel.h, the lanes' in
# src/loop_lanes.h) do, and they must compute what the x86-64 kernel computes.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -ffp-contract=off)

# -DADAPTUNE_SANITIZE=ON (scripts/test-sanitizers.sh, its own build dir build-asan/): every target
# compiled and linked with AddressSanitizer (and LeakSanitizer), UndefinedBehaviorSanitizer and
# float-cast-overflow, each finding fatal (-fno-sanitize-recover=all), at -O1 -g with frame
# pointers so that the reports carry usable stacks.
option(ADAPTUNE_SANITIZE "Build with ASan, UBSan and float-cast-overflow (findings fatal)" OFF)
if(ADAPTUNE_SANITIZE)
  set(ADAPTUNE_SANITIZE_FLAGS -fsanitize=address,undefined,float-cast-overflow
                              -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${ADAPTUNE_SANITIZE_FLAGS} -O1 -g)
  add_link_options(${ADAPTUNE_SANITIZE_FLAGS})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(benchmark QUIET)
include(GNUInstallDirs)
# Tests (and GoogleTest) only with BUILD_TESTING (on by default); the tool and the libraries
# build without them.
option(BUILD_TESTING "Build the tests (needs GoogleTest)" ON)

# Program version: the project version plus the git commit of the source tree, written to
# build/generated/adaptune/version.h when the build is configured and again at every build (the
# adaptune_version target, on which adaptune_core and so every target that includes the header
# depends). The header changes only when `git describe` does: a new commit, or the tree turning
# dirty or clean.
set(ADAPTUNE_SOURCE_DIR ${CMAKE_SOURCE_DIR})
set(ADAPTUNE_VERSION ${PROJECT_VERSION})
set(ADAPTUNE_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/adaptune/version.h)
find_package(Git QUIET)
set(ADAPTUNE_GIT_EXECUTABLE ${GIT_EXECUTABLE})
include(cmake/version.cmake)
add_custom_target(
  adaptune_version
  COMMAND ${CMAKE_COMMAND} -DADAPTUNE_SOURCE_DIR=${ADAPTUNE_SOURCE_DIR}
          -DADAPTUNE_GIT_EXECUTABLE=${ADAPTUNE_GIT_EXECUTABLE}
          -DADAPTUNE_VERSION=${ADAPTUNE_VERSION} -DADAPTUNE_VERSION_HEADER=${ADAPTUNE_VERSION_HEADER}
          -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${ADAPTUNE_VERSION_HEADER}
  COMMENT "Program version: the git commit of the source tree"
  VERBATIM)

# Layers, each one library target with its declared dependencies:
#   adaptune_core (src/, src/controllers/) <- adaptune_evaluators (evaluators/)
#   <- adaptune_tuner (tuner/) <- adaptune_report (report/) <- adaptune (app/).
# A layer sees only its own folder and the folders of the layers below it: each target's
# include path is a folder of symbolic links (build/layers/<layer>/) holding just its own
# source folder, and the lower layers' come with their targets. An upward #include
# ("adaptune/tuner/..." from src/) is a compile error. The libraries' headers are included as
# "adaptune/<folder>/...", as they are installed (PREFIX/include/adaptune/<folder>/), so that
# they cannot be taken for a consumer's own src/, tuner/, ... Each folder's sources are globbed,
# so adding a block (or a controller's file pair) needs no edit here.
set(ADAPTUNE_LAYERS ${CMAKE_BINARY_DIR}/layers)
# adaptune_layer(TARGET FOLDER [UNDER]): build/layers/TARGET/[UNDER/]FOLDER links to FOLDER.
function(adaptune_layer target folder)
  set(dir ${ADAPTUNE_LAYERS}/${target})
  if(ARGC GREATER 2)
    set(dir ${dir}/${ARGV2})
  endif()
  file(MAKE_DIRECTORY ${dir})
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${folder} ${dir}/${folder} SYMBOLIC)
endfunction()

file(GLOB ADAPTUNE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cc
     ${CMAKE_SOURCE_DIR}/src/controllers/*.cc)
adaptune_layer(adaptune_core src adaptune)
add_library(adaptune_core STATIC ${ADAPTUNE_CORE_SOURCES})
target_include_directories(
  adaptune_core PUBLIC $<BUILD_INTERFACE:${ADAPTUNE_LAYERS}/adaptune_core>
                       $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(adaptune_core PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json)
target_compile_features(adaptune_core PUBLIC cxx_std_20)
add_dependencies(adaptune_core adaptune_version)

file(GLOB ADAPTUNE_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/evaluators/*.cc)
adaptune_layer(adaptune_evaluators evaluators adaptune)
add_library(adaptune_evaluators STATIC ${ADAPTUNE_EVAL_SOURCES})
target_include_directories(adaptune_evaluators
                           PUBLIC $<BUILD_INTERFACE:${ADAPTUNE_LAYERS}/adaptune_evaluators>)
target_link_libraries(adaptune_evaluators PUBLIC adaptune_core NLopt::nlopt)

file(GLOB ADAPTUNE_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tuner/*.cc)
adaptune_layer(adaptune_tuner tuner adaptune)
add_library(adaptune_tuner STATIC ${ADAPTUNE_TUNER_SOURCES})
target_include_directories(adaptune_tuner
                           PUBLIC $<BUILD_INTERFACE:${ADAPTUNE_LAYERS}/adaptune_tuner>)
target_link_libraries(adaptune_tuner PUBLIC adaptune_evaluators NLopt::nlopt)

file(GLOB ADAPTUNE_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/report/*.cc)
adaptune_layer(adaptune_report report adaptune)
add_library(adaptune_report STATIC ${ADAPTUNE_REPORT_SOURCES})
target_include_directories(adaptune_report
                           PUBLIC $<BUILD_INTERFACE:${ADAPTUNE_LAYERS}/adaptune_report>)
target_link_libraries(adaptune_report PUBLIC adaptune_tuner)

# The application: main, one file per subcommand, the pipeline. Its main is thin.
file(GLOB ADAPTUNE_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/app/*.cc)
adaptune_layer(adaptune app)
add_executable(adaptune ${ADAPTUNE_APP_SOURCES})
target_include_directories(adaptune PRIVATE ${ADAPTUNE_LAYERS}/adaptune)
target_link_libraries(adaptune PRIVATE adaptune_report CLI11::CLI11)
# The installed default case (app/common.cc, DefaultConfigPath): share/adaptune/configs relative
# to the installed bin/.
file(RELATIVE_PATH ADAPTUNE_SHARE_FROM_BIN /prefix/${CMAKE_INSTALL_BINDIR}
     /prefix/${CMAKE_INSTALL_DATADIR}/adaptune/configs)
target_compile_definitions(adaptune PRIVATE ADAPTUNE_SHARE_FROM_BIN="${ADAPTUNE_SHARE_FROM_BIN}")
# Optional: distribution over the ranks of an MPI job (app/mpi.h; Debian libopenmpi-dev).
option(ADAPTUNE_WITH_MPI "Build adaptune with MPI (mpirun -np N adaptune tune|pareto|map|montecarlo ...)" OFF)
if(ADAPTUNE_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(adaptune PRIVATE MPI::MPI_CXX)
  target_compile_definitions(adaptune PRIVATE ADAPTUNE_WITH_MPI)
endif()

if(benchmark_FOUND)
  file(GLOB ADAPTUNE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cc)
  if(ADAPTUNE_BENCH_SOURCES)
    add_executable(adaptune_benchmarks ${ADAPTUNE_BENCH_SOURCES})
    target_link_libraries(adaptune_benchmarks PRIVATE adaptune_report benchmark::benchmark)
  endif()
endif()

# One namespaced name per layer, the same inside this build (add_subdirectory) and for an
# installed package (find_package(adaptune)): adaptune::core, ::evaluators, ::tuner, ::report.
foreach(layer core evaluators tuner report)
  set_target_properties(adaptune_${layer} PROPERTIES EXPORT_NAME ${layer})
  add_library(adaptune::${layer} ALIAS adaptune_${layer})
endforeach()

# The installed package: cmake --install build --prefix PREFIX (cmake/install.cmake).
include(cmake/install.cmake)

if(BUILD_TESTING)
  enable_testing()
  add_subdirectory(tests)
endif()

# Python bindings (python/): on by default; needs pybind11 (scripts/install-deps.sh).
option(ADAPTUNE_PYTHON "Build the Python bindings (pybind11) and their tests" ON)
if(ADAPTUNE_PYTHON)
  add_subdirectory(python)
endif()
