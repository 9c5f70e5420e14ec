# SPDX-License-Identifier: Apache-2.0
# Packaging checks, each a CMake script that configures and builds a small separate
# project, so they test what a user of Takens sees:
#  - package.install_downstream: `cmake --install` of this build into a fresh prefix, then
#    examples/downstream built against it (find_package(Takens CONFIG REQUIRED)) and run, the
#    same file built with pkg-config, and the components, version and error paths of
#    TakensConfig.cmake (components/);
#  - package.subproject: a project that add_subdirectory()s Takens with nothing switched off
#    gets none of Takens' tests, builds nothing it does not link and keeps its empty build type;
#    the core configures with Eigen alone (HDF5, CLI11, GTest, benchmark, pkg-config hidden).
set(pkg_args -DCMAKE_GENERATOR=${CMAKE_GENERATOR} -DCXX=${CMAKE_CXX_COMPILER}
  -DSOURCE=${PROJECT_SOURCE_DIR} -DHERE=${CMAKE_CURRENT_SOURCE_DIR})
include(GNUInstallDirs)  # the places the install rules use (cmake/TakensInstall.cmake)
add_test(NAME package.install_downstream
  COMMAND ${CMAKE_COMMAND} ${pkg_args} -DBUILD=${PROJECT_BINARY_DIR}
          -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DDOCDIR=${CMAKE_INSTALL_DOCDIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install -P ${CMAKE_CURRENT_SOURCE_DIR}/install_downstream.cmake)
add_test(NAME package.subproject
  COMMAND ${CMAKE_COMMAND} ${pkg_args} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/subproject
          -P ${CMAKE_CURRENT_SOURCE_DIR}/subproject.cmake)
set_tests_properties(package.install_downstream package.subproject PROPERTIES TIMEOUT 300
  LABELS package)

# The man pages and bash completion of `takens`, installed into a fresh prefix, cover every
# subcommand and option of its --help (cli_docs_install.py).
if(TARGET takens_cli_docs)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME package.cli_docs
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli_docs_install.py
      ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR} $<TARGET_FILE:takens_cli>
      ${PROJECT_SOURCE_DIR}/tools/cli_docs.py ${CMAKE_CURRENT_BINARY_DIR}/cli_docs)
  set_tests_properties(package.cli_docs PROPERTIES TIMEOUT 120 LABELS package)
endif()
