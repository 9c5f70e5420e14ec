# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(takens VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Short-term anticipation of human body motion by DMD with delays")

# A good subproject: nothing is forced on a parent project. The build type defaults
# to Release only when Takens is the top-level project; tests, benchmarks, the `takens` program
# and the install rules default to on only then; a parent's `all` builds only the Takens
# libraries it links (EXCLUDE_FROM_ALL below).
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

option(TAKENS_BUILD_SIM "Build Takens::sim (needs HDF5)" ON)
option(TAKENS_BUILD_DRIVERS "Build the hardware drivers (libserialport, hidapi, libusb)" ON)
option(TAKENS_BUILD_TOOLS "Build the takens program (needs TAKENS_BUILD_SIM and CLI11)"
  ${PROJECT_IS_TOP_LEVEL})
option(TAKENS_BUILD_TESTS "Build the GoogleTest suites" ${PROJECT_IS_TOP_LEVEL})
option(TAKENS_BUILD_BENCH "Build the Google Benchmark binaries" ${PROJECT_IS_TOP_LEVEL})
option(TAKENS_BUILD_PYTHON "Build the Python package (python/) in a venv and test it (needs sim)"
  ${PROJECT_IS_TOP_LEVEL})
option(TAKENS_BUILD_FIRMWARE "Cross-build the Cortex-M4F firmware and run it under QEMU" OFF)
option(TAKENS_INSTALL "Install rules, TakensConfig.cmake and takens.pc" ${PROJECT_IS_TOP_LEVEL})
option(TAKENS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(TAKENS_BUILD_TOOLS AND NOT TAKENS_BUILD_SIM)
  message(FATAL_ERROR "TAKENS_BUILD_TOOLS needs TAKENS_BUILD_SIM")
endif()
if((TAKENS_BUILD_TESTS OR TAKENS_BUILD_BENCH) AND NOT (TAKENS_BUILD_SIM AND TAKENS_BUILD_TOOLS))
  message(FATAL_ERROR "TAKENS_BUILD_TESTS and TAKENS_BUILD_BENCH need TAKENS_BUILD_SIM and "
                      "TAKENS_BUILD_TOOLS")
endif()

# Where the shared, non-redistributable data sets live (tests skip when it is absent).
set(TAKENS_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared data folder")

# In a parent project the libraries are built only when something links them.
set(takens_exclude "")
if(NOT PROJECT_IS_TOP_LEVEL)
  set(takens_exclude EXCLUDE_FROM_ALL)
endif()

# Warning flags of Takens' own sources (linked through $<BUILD_INTERFACE:...>: never exported).
add_library(takens_warnings INTERFACE)
target_compile_options(takens_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion)
if(TAKENS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # Eigen's SSE code for std::complex<float> loads a (4-byte aligned) pair of floats through a
  # double* (Packet2cf's pset1/ploaddup): harmless, but UBSan's alignment check stops on it.
  # Scalar Eigen keeps the check on for everything else.
  add_compile_definitions(EIGEN_DONT_VECTORIZE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(lib)
if(TAKENS_BUILD_SIM)
  add_subdirectory(sim ${takens_exclude})
  add_subdirectory(app ${takens_exclude})
endif()
if(TAKENS_BUILD_DRIVERS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/drivers/CMakeLists.txt)
  add_subdirectory(drivers ${takens_exclude})
endif()
if(TAKENS_BUILD_TOOLS)
  add_subdirectory(sinks)  # the live view and OSC of `takens anticipate`
  add_subdirectory(tools)
endif()

if(TAKENS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TAKENS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(TAKENS_BUILD_PYTHON AND TAKENS_BUILD_SIM)
  add_subdirectory(python)
endif()
if(TAKENS_BUILD_FIRMWARE)
  add_subdirectory(firmware)
endif()
if(TAKENS_INSTALL)
  include(cmake/TakensInstall.cmake)
endif()
