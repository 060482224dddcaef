# Install rules of the adaptune package (included by the top-level CMakeLists.txt):
#   PREFIX/include/adaptune/{src,evaluators,tuner,report}/*.h and adaptune/version.h
#   PREFIX/lib/libadaptune_{core,evaluators,tuner,report}.a
#   PREFIX/bin/adaptune
#   PREFIX/lib/cmake/adaptune/adaptune{Config,ConfigVersion,Targets}.cmake
#   PREFIX/lib/pkgconfig/adaptune.pc
#   PREFIX/share/adaptune/configs/ (paper.json, the default case of the installed adaptune)
#   PREFIX/share/doc/adaptune/ (README, LICENSE, CHANGELOG, docs/, configs/README.md)
# The headers keep the layout of the source tree under adaptune/, as the library includes them
# ("adaptune/src/config.h"): PREFIX/include alone is on a consumer's include path, and a
# consumer writes #include <adaptune/src/config.h>.
include(CMakePackageConfigHelpers)

set(ADAPTUNE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/adaptune)
set(ADAPTUNE_HEADER_DIR ${CMAKE_INSTALL_INCLUDEDIR}/adaptune)

foreach(folder src evaluators tuner report)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${folder}/ DESTINATION ${ADAPTUNE_HEADER_DIR}/${folder}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(FILES ${CMAKE_BINARY_DIR}/generated/adaptune/version.h DESTINATION ${ADAPTUNE_HEADER_DIR})

install(TARGETS adaptune_core adaptune_evaluators adaptune_tuner adaptune_report adaptune
        EXPORT adaptuneTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT adaptuneTargets NAMESPACE adaptune:: DESTINATION ${ADAPTUNE_CMAKE_DIR})

configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/adaptuneConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/package/adaptuneConfig.cmake
                              INSTALL_DESTINATION ${ADAPTUNE_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_DATADIR)
# 0.x: a minor release may change the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/package/adaptuneConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/package/adaptuneConfig.cmake
              ${CMAKE_BINARY_DIR}/package/adaptuneConfigVersion.cmake
        DESTINATION ${ADAPTUNE_CMAKE_DIR})

# pkg-config: the same libraries, the dependencies by their own .pc names.
set(ADAPTUNE_PC_NLOPT nlopt)
if(TARGET NLopt::nlopt)
  get_target_property(_nlopt_loc NLopt::nlopt LOCATION)
  if(_nlopt_loc MATCHES "nlopt_cxx")
    set(ADAPTUNE_PC_NLOPT nlopt_cxx)
  endif()
endif()
# Relocatable: the prefix is found from the .pc file's own folder (pkg-config's pcfiledir), so
# cmake --install --prefix PREFIX needs no reconfiguration.
file(RELATIVE_PATH ADAPTUNE_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" ADAPTUNE_PC_TO_PREFIX "${ADAPTUNE_PC_TO_PREFIX}")
configure_file(${CMAKE_SOURCE_DIR}/cmake/adaptune.pc.in ${CMAKE_BINARY_DIR}/package/adaptune.pc
               @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/package/adaptune.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The case files: the installed adaptune's default --config is
# PREFIX/share/adaptune/configs/paper.json (app/common.cc, DefaultConfigPath).
install(FILES ${CMAKE_SOURCE_DIR}/configs/paper.json ${CMAKE_SOURCE_DIR}/configs/README.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/adaptune/configs)
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/LICENSE
              ${CMAKE_SOURCE_DIR}/CHANGELOG.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
# The documents refer to configs/README.md (the config keys) relative to the checkout's root:
# DOCDIR keeps that layout, so that their links resolve in the installed copy too.
install(FILES ${CMAKE_SOURCE_DIR}/configs/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/configs)
