cmake_minimum_required(VERSION 3.25)
project(takens VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Short-term anticipation of human body motion by DMD with delays")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TAKENS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TAKENS_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(TAKENS_BUILD_DRIVERS "Build the hardware drivers (libserialport, hidapi, libusb)" ON)
option(TAKENS_BUILD_FIRMWARE "Cross-build the Cortex-M4F firmware and run it under QEMU" OFF)
option(TAKENS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

# Where the shared, non-redistributable data sets live (tests skip when it is absent).
set(TAKENS_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared data folder")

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
add_subdirectory(sim)
if(TAKENS_BUILD_DRIVERS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/drivers/CMakeLists.txt)
  add_subdirectory(drivers)
endif()
add_subdirectory(sinks)  # the live view and OSC of `takens anticipate` (issue 16)
add_subdirectory(tools)

if(TAKENS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TAKENS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(TAKENS_BUILD_FIRMWARE)
  add_subdirectory(firmware)
endif()
