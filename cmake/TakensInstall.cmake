# SPDX-License-Identifier: Apache-2.0
# Install rules: headers, the libraries, the `takens` program, a CMake package
# (TakensConfig.cmake: find_package(Takens CONFIG COMPONENTS core sim app drivers), targets
# Takens::core, Takens::sim, Takens::app, Takens::drivers) and pkg-config files (takens.pc for the
# core, takens-sim.pc, takens-app.pc, takens-drivers.pc), in the GNUInstallDirs places. Included by the root
# CMakeLists.txt when TAKENS_INSTALL is on (the default when Takens is the top-level project).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(TAKENS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Takens)
set(TAKENS_COMPONENTS core)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  COMPONENT core)
install(TARGETS takens_core EXPORT TakensCoreTargets)
install(EXPORT TakensCoreTargets NAMESPACE Takens:: DESTINATION ${TAKENS_CMAKE_DIR}
  COMPONENT core)

if(TARGET takens_sim)
  list(APPEND TAKENS_COMPONENTS sim)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/sim/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS takens_sim EXPORT TakensSimTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT TakensSimTargets NAMESPACE Takens:: DESTINATION ${TAKENS_CMAKE_DIR})
endif()
if(TARGET takens_app)
  list(APPEND TAKENS_COMPONENTS app)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/app/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
    PATTERN "*.in" EXCLUDE)
  install(FILES ${PROJECT_BINARY_DIR}/app/include/takens/app/version.hpp
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/takens/app)
  install(TARGETS takens_app EXPORT TakensAppTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT TakensAppTargets NAMESPACE Takens:: DESTINATION ${TAKENS_CMAKE_DIR})
endif()
if(TARGET takens_drivers)
  list(APPEND TAKENS_COMPONENTS drivers)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/drivers/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS takens_drivers EXPORT TakensDriversTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT TakensDriversTargets NAMESPACE Takens:: DESTINATION ${TAKENS_CMAKE_DIR})
endif()
if(TARGET takens_cli)
  install(TARGETS takens_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
# The licence, NOTICE and the third-party licence texts it names, in share/doc/takens.
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/NOTICE
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/LICENSES DESTINATION ${CMAKE_INSTALL_DOCDIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/TakensConfig.cmake.in
  ${PROJECT_BINARY_DIR}/TakensConfig.cmake INSTALL_DESTINATION ${TAKENS_CMAKE_DIR})
# 0.1.x: a consumer asking for 0.1 gets any 0.1.y, never 0.2 (the API still moves between minors).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/TakensConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/TakensConfig.cmake ${PROJECT_BINARY_DIR}/TakensConfigVersion.cmake
  DESTINATION ${TAKENS_CMAKE_DIR})

# pkg-config: paths relative to ${prefix} (pcfiledir), so the prefix can move.
file(RELATIVE_PATH TAKENS_PC_PREFIX_FROM_PCDIR
  /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
foreach(comp IN LISTS TAKENS_COMPONENTS)
  if(comp STREQUAL "core")
    set(pc_name takens)
  else()
    set(pc_name takens-${comp})
  endif()
  configure_file(${CMAKE_CURRENT_LIST_DIR}/${pc_name}.pc.in ${PROJECT_BINARY_DIR}/${pc_name}.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/${pc_name}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endforeach()
