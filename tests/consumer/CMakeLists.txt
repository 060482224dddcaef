# A program outside adaptune that uses its installed C++ package, as a user's project would:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build
# (built and run against a fresh install by tests/consumer/run.cmake, the ctest
# Package.ConsumerBuildsAgainstTheInstalledTree).
cmake_minimum_required(VERSION 3.20)
project(adaptune_consumer LANGUAGES CXX)

find_package(adaptune 0.1 REQUIRED)

add_executable(consumer main.cc)
# adaptune::report brings the layers below it (tuner, evaluators, core) and C++20.
target_link_libraries(consumer PRIVATE adaptune::report)
# The consumer's own headers (src/config.h, a path adaptune's headers have too) come first.
target_include_directories(consumer BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The installed default case, from the package's adaptune_CONFIG_DIR.
target_compile_definitions(consumer PRIVATE ADAPTUNE_CASE="${adaptune_CONFIG_DIR}/paper.json")
