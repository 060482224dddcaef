include(GoogleTest)
# tests/ mirrors the source folders; every *_test.cc becomes one GoogleTest executable.
file(GLOB_RECURSE ADAPTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src ${ADAPTUNE_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE adaptune_lib GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ADAPTUNE_BINARY="$<TARGET_FILE:adaptune>"
                                             ADAPTUNE_CONFIG_DIR="${CMAKE_SOURCE_DIR}/configs")
  add_dependencies(${name} adaptune)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()
