# SPDX-License-Identifier: Apache-2.0
takens_add_test(test_drivers
  SOURCES
    proto/test_witmotion.cpp
    proto/test_xbus.cpp
    proto/test_hid.cpp
    proto/test_suit.cpp
    test_frame_assembler.cpp
    test_no_alloc.cpp
    test_end_to_end.cpp
    test_live_path.cpp
  LIBS Takens::drivers)
target_compile_definitions(test_drivers PRIVATE
  TAKENS_DRIVERS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
# data_path.hpp (tests/), test_util.hpp (tests/drivers)
target_include_directories(test_drivers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_CURRENT_SOURCE_DIR})

find_package(PkgConfig REQUIRED)
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
if(UMOCKDEV_FOUND)
  takens_add_test(test_drivers_transport SOURCES io/test_transport.cpp io/test_usb_umockdev.cpp
    LIBS Takens::drivers PkgConfig::UMOCKDEV)
  target_include_directories(test_drivers_transport PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_drivers_transport PRIVATE
    TAKENS_DRIVERS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
  if(UMOCKDEV_WRAPPER)
    # The same binary under the umockdev preload library: the mocked-device tests run here.
    add_test(NAME drivers.transport.umockdev
      COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_drivers_transport>)
    if(TAKENS_SANITIZE)  # the preload library comes before the ASan runtime
      set_tests_properties(drivers.transport.umockdev PROPERTIES
        ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0")
    endif()
  endif()
  # hidapi's libusb backend absent (another file name to dlopen): a clear error, hidraw works.
  add_test(NAME drivers.transport.hidapi_libusb_absent
    COMMAND test_drivers_transport --gtest_filter=TransportHidLibusb.AbsentLibraryIsAClearError)
  set_tests_properties(drivers.transport.hidapi_libusb_absent PROPERTIES
    ENVIRONMENT "TAKENS_HIDAPI_LIBUSB=libhidapi-libusb-absent.so.0"
    PASS_REGULAR_EXPRESSION "\\[  PASSED  \\] 1 test")
endif()

# The live subcommands end to end (fake-device, record, anticipate, devices) through ptys.
if(TARGET takens_cli)
  if(TARGET test_drivers_transport)  # `takens record` of a mocked suit hub on USB
    target_compile_definitions(test_drivers_transport PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
    add_dependencies(test_drivers_transport takens_cli)
  endif()
  # The kill/restart tests run alone: while a fake device is away, the kernel may hand the
  # freed pseudo-terminal numbers to another test's fake device, and the recorder, reopening the
  # device's link, would read that device's samples (seen in CI under ctest -j2 as ~100 samples
  # "received" but "late").
  set(kill_tests LiveCli.KillingAndRestartingTheFakeDeviceLosesNothingReceived
    LiveCli.ThreeOutagesOfASuitHubSlipNoSample LiveCli.AnotherSuitHubAtTheSameLinkIsRefused
    LiveCli.AnotherMtiAtTheSameLinkIsRefusedAndTheFirstIsTakenBack)
  list(JOIN kill_tests ":" kill_filter)
  takens_add_test(test_live_cli SOURCES test_live_cli.cpp LIBS Takens::app
    TEST_FILTER "-${kill_filter}")
  foreach(kill_test IN LISTS kill_tests)
    add_test(NAME ${kill_test} COMMAND test_live_cli --gtest_filter=${kill_test})
    set_tests_properties(${kill_test} PROPERTIES RUN_SERIAL TRUE TIMEOUT 120
      PASS_REGULAR_EXPRESSION "\\[  PASSED  \\] 1 test")
  endforeach()
  target_compile_definitions(test_live_cli PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
  target_include_directories(test_live_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)  # data_path.hpp
  add_dependencies(test_live_cli takens_cli)
  find_program(UMOCKDEV_RUN umockdev-run)
  if(UMOCKDEV_RUN)
    # `takens devices --format json` on the machine DEVICE_FILE describes; passes on REGEX.
    function(takens_add_devices_test name device_file regex)
      add_test(NAME ${name}
        COMMAND ${UMOCKDEV_RUN} --device ${CMAKE_CURRENT_SOURCE_DIR}/data/${device_file}
          -- $<TARGET_FILE:takens_cli> devices --format json)
      set_tests_properties(${name} PROPERTIES TIMEOUT 30 PASS_REGULAR_EXPRESSION "${regex}")
      if(TAKENS_SANITIZE)  # the preload library comes before the ASan runtime
        set_tests_properties(${name} PROPERTIES ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0")
      endif()
    endfunction()
    # One FTDI adapter (umockdev's description of a FT232R at 1-2 with its ttyUSB0, as in
    # test_transport.cpp): listed with its USB id and spec.
    takens_add_devices_test(drivers.live.devices_umockdev_ftdi ftdi-ft232r-ttyusb0.umockdev
      "\"kind\": \"serial\", \"spec\": \"witmotion:/dev/ttyUSB0@115200\", \"path\": \"/dev/ttyUSB0\", \"usb_id\": \"0403:6001\"")
    # A suit hub (1209:7a4b at 1-4) and a USB HID sensor hub whose kernel driver made no hidraw
    # node (1-5, the AMD SFH accelerometer descriptor in sysfs): listed as suit:usb:1-4 (libusb)
    # and hid:usb:1-5:1.0 (hidapi's libusb backend).
    takens_add_devices_test(drivers.live.devices_umockdev_usb suit-hub-and-sensor-hub-usb.umockdev
      "\"kind\": \"hid\", \"spec\": \"hid:usb:1-5:1.0\", \"path\": \"usb:1-5:1.0\", \"usb_id\": \"1022:0001\", \"description\": \"Sensor Hub [(]USB, no hidraw node[)]\"}.*\"kind\": \"usb\", \"spec\": \"suit:usb:1-4\", \"path\": \"usb:1-4\", \"usb_id\": \"1209:7a4b\"")
  endif()
endif()
