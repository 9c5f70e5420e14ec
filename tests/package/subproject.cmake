# SPDX-License-Identifier: Apache-2.0
# See CMakeLists.txt. Arguments: WORK, SOURCE, HERE, CMAKE_GENERATOR, CXX.
include(${HERE}/common.cmake)
file(REMOVE_RECURSE ${WORK})
set(b ${WORK}/default)
run("configure" ${CMAKE_COMMAND} -S ${HERE}/subproject -B ${b} -G ${CMAKE_GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX} -DTAKENS_SOURCE=${SOURCE})
# No cache variable forced on the parent: its build type stays empty.
file(STRINGS ${b}/CMakeCache.txt build_type REGEX "^CMAKE_BUILD_TYPE:")
if(NOT build_type MATCHES "^CMAKE_BUILD_TYPE:[A-Z]+=$")
  message(FATAL_ERROR "the consumer's build type was changed: ${build_type}")
endif()
run("build" ${CMAKE_COMMAND} --build ${b})
# Only what the consumer links (the header-only core) was built: no Takens library (each in its
# folder's build folder) or program (tools/takens).
# Files only: the folder of a generated header (app/include/takens) is no program.
file(GLOB built LIST_DIRECTORIES false ${b}/takens/*/*.a ${b}/takens/*/*.so ${b}/takens/*/*/takens)
if(built)
  message(FATAL_ERROR "the consumer's build made Takens files it does not link: ${built}")
endif()
# Its ctest holds its own test only.
run("ctest -N" ${CMAKE_COMMAND} -E chdir ${b} ctest -N)
if(NOT run_out MATCHES "Total Tests: 1\n" OR NOT run_out MATCHES "consumer.forecast")
  message(FATAL_ERROR "the consumer's ctest is not its one test:\n${run_out}")
endif()
run("consumer" ${b}/consumer)

# The core alone configures with Eigen as its only dependency.
run("configure, core only" ${CMAKE_COMMAND} -S ${HERE}/subproject -B ${WORK}/core-only
    -G ${CMAKE_GENERATOR} -DCMAKE_CXX_COMPILER=${CXX} -DTAKENS_SOURCE=${SOURCE}
    -DTAKENS_BUILD_SIM=OFF -DTAKENS_BUILD_DRIVERS=OFF
    -DCMAKE_DISABLE_FIND_PACKAGE_HDF5=ON -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON
    -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON
    -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON -DCMAKE_DISABLE_FIND_PACKAGE_Threads=ON)
message(STATUS "subproject ok")
