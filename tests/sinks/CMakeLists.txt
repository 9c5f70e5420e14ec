# SPDX-License-Identifier: Apache-2.0
# Takens::sinks: the JSON form and the HTTP server over loopback; OSC end to end; the
# page in a headless browser.
find_package(nlohmann_json 3 REQUIRED)
takens_add_test(test_sinks SOURCES test_event_json.cpp test_event_server.cpp
  LIBS Takens::sinks nlohmann_json::nlohmann_json)

if(TARGET takens_cli AND TARGET takens_drivers)  # `takens anticipate` and `fake-device`
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
  takens_add_test(test_osc_live SOURCES test_osc_live.cpp LIBS PkgConfig::LIBLO
    nlohmann_json::nlohmann_json)
  target_compile_definitions(test_osc_live PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
  target_include_directories(test_osc_live PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)  # data_path.hpp
  add_dependencies(test_osc_live takens_cli)

  # The page in headless Chromium (tests/sinks/browser_test.py; skipped when chromium is absent).
  # Alone: it kills and restarts a fake device on a pty, as the live kill/restart test does.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME sinks.browser_live_view
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py
      $<TARGET_FILE:takens_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/browser
      --screenshot ${CMAKE_CURRENT_BINARY_DIR}/live-view.png)
  set_tests_properties(sinks.browser_live_view PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    TIMEOUT 90)

  # The OSC bundles read by an independent decoder: Debian's python3-liblo, a module of Debian's
  # python3 (skipped, 77, without it).
  find_program(TAKENS_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(TAKENS_DEBIAN_PYTHON3)
    add_test(NAME sinks.osc_bundles_python_liblo
      COMMAND ${TAKENS_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/osc_bundle_test.py
        $<TARGET_FILE:takens_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/osc_bundles)
    set_tests_properties(sinks.osc_bundles_python_liblo PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 90)
  endif()
endif()
