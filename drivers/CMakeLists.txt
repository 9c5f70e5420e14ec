# SPDX-License-Identifier: Apache-2.0
# Takens::drivers: pure protocol decoders/encoders (WitMotion, Xsens Xbus, HID sensors, the Takens
# suit protocol), a frame assembler, and the transports (libserialport, hidapi, libusb-1.0).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
# hidapi: only its header at build time. Both backends (libhidapi-hidraw.so.0,
# libhidapi-libusb.so.0) export the same symbols and call them through the PLT, so neither is
# linked: hid_device.cpp dlopens each with RTLD_LOCAL on first use.
pkg_check_modules(HIDAPI_HIDRAW REQUIRED hidapi-hidraw)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

# The pure parts (no I/O): the protocol decoders/encoders (src/proto) and the glue that joins
# them in data-flow order (spec, sample_source, device_clock, frame_assembler); also built on
# their own for the fuzzers.
set(TAKENS_DRIVERS_PURE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/witmotion.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/witmotion_time.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/xbus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/xbus_config.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/hid_descriptor.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/hid_sensor.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/suit.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proto/suit_sites.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/spec.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/sample_source.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/device_clock.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/frame_assembler.cpp
)
add_library(takens_drivers STATIC
  ${TAKENS_DRIVERS_PURE_SOURCES}
  src/io/error.cpp
  src/io/serial.cpp
  src/io/hid_device.cpp
  src/io/usb.cpp
  src/io/pty.cpp
  src/io/link.cpp
  src/session.cpp      # the transports and the pure parts joined: reader threads, reconnection
  src/fake_device.cpp  # the encoders on pseudo-terminals: what `takens fake-device` serves
)
add_library(Takens::drivers ALIAS takens_drivers)
set_target_properties(takens_drivers PROPERTIES EXPORT_NAME drivers)
target_include_directories(takens_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(takens_drivers PUBLIC cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(takens_drivers
  PUBLIC Threads::Threads
  PRIVATE $<BUILD_INTERFACE:takens_warnings> PkgConfig::LIBSERIALPORT PkgConfig::LIBUSB ${CMAKE_DL_LIBS})
target_include_directories(takens_drivers PRIVATE ${HIDAPI_HIDRAW_INCLUDE_DIRS})

option(TAKENS_BUILD_FUZZERS "Build the libFuzzer targets of the decoders (clang only)" OFF)
if(TAKENS_BUILD_FUZZERS AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_subdirectory(fuzz)
endif()
if(TAKENS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
