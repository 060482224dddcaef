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
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# No -ffast-math and no -march=native: results must be bit-identical across machines of the
# same kind and across thread counts.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark QUIET)

# Program version: the project version plus the git commit the build was configured from.
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} describe --always --dirty --abbrev=12
                OUTPUT_VARIABLE ADAPTUNE_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ADAPTUNE_GIT)
  set(ADAPTUNE_GIT "unknown")
endif()
configure_file(src/version.h.in ${CMAKE_BINARY_DIR}/generated/adaptune/version.h @ONLY)

# One library holds the simulation core, the evaluators and the tuner; the executable's main is
# thin. Each folder's sources are globbed so that adding a block needs no edit here.
file(GLOB ADAPTUNE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cc
     ${CMAKE_SOURCE_DIR}/src/controllers/*.cc)
file(GLOB ADAPTUNE_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/evaluators/*.cc)
file(GLOB ADAPTUNE_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tuner/*.cc)
add_library(adaptune_lib STATIC ${ADAPTUNE_CORE_SOURCES} ${ADAPTUNE_EVAL_SOURCES}
                                ${ADAPTUNE_TUNER_SOURCES})
target_include_directories(adaptune_lib PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(adaptune_lib PUBLIC Eigen3::Eigen NLopt::nlopt TBB::tbb
                                          nlohmann_json::nlohmann_json)
target_compile_definitions(adaptune_lib PUBLIC ADAPTUNE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

file(GLOB ADAPTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.cc)
add_executable(adaptune ${ADAPTUNE_CLI_SOURCES})
target_link_libraries(adaptune PRIVATE adaptune_lib CLI11::CLI11)

if(benchmark_FOUND)
  file(GLOB ADAPTUNE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cc)
  if(ADAPTUNE_BENCH_SOURCES)
    add_executable(adaptune_benchmarks ${ADAPTUNE_BENCH_SOURCES})
    target_link_libraries(adaptune_benchmarks PRIVATE adaptune_lib benchmark::benchmark)
  endif()
endif()

enable_testing()
add_subdirectory(tests)
