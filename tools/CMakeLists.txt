# SPDX-License-Identifier: Apache-2.0
# The `takens` command-line program: one binary, one source file per subcommand. The target is
# takens_cli (a parent project may have its own `takens`); the file it builds is `takens`.
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(takens_cli
  takens/main.cpp
  takens/output.cpp
  takens/cmd_eval.cpp
  takens/print_mpjpe.cpp
  takens/cmd_simulate.cpp
  takens/cmd_replay.cpp
  takens/cmd_train.cpp
)
set_target_properties(takens_cli PROPERTIES OUTPUT_NAME takens)
target_link_libraries(takens_cli PRIVATE Takens::core Takens::app CLI11::CLI11 Threads::Threads
  nlohmann_json::nlohmann_json takens_warnings)
# `takens --version` prints project(VERSION) of the top CMakeLists.txt and the build
# (takens/app/version.hpp of Takens::app).
if(TARGET Takens::drivers)
  target_link_libraries(takens_cli PRIVATE Takens::drivers Takens::sinks)
  target_compile_definitions(takens_cli PRIVATE TAKENS_HAVE_DRIVERS=1)
  # The live-device subcommands: devices, record, anticipate, fake-device.
  target_sources(takens_cli PRIVATE
    takens/live.cpp
    takens/cmd_devices.cpp
    takens/cmd_record.cpp
    takens/cmd_anticipate.cpp
    takens/cmd_fake_device.cpp
  )
endif()

# The man pages (help2man) and the bash completion, made from the program's own --help at every
# link (tools/cli_docs.py), so they cannot drift from it; cmake --install puts them in
# share/man/man1 and share/bash-completion/completions (cmake/TakensInstall.cmake).
option(TAKENS_CLI_DOCS "Man pages and bash completion of takens, from its --help (needs help2man)"
  ${PROJECT_IS_TOP_LEVEL})
if(TAKENS_CLI_DOCS)
  find_program(TAKENS_HELP2MAN help2man)
  if(NOT TAKENS_HELP2MAN)
    message(FATAL_ERROR "help2man (Debian: help2man) not found: run scripts/setup.sh, or "
                        "configure with -DTAKENS_CLI_DOCS=OFF")
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(TAKENS_CLI_DOCS_DIR ${CMAKE_CURRENT_BINARY_DIR}/cli-docs)
  add_custom_command(OUTPUT ${TAKENS_CLI_DOCS_DIR}/stamp
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${TAKENS_CLI_DOCS_DIR}/man ${TAKENS_CLI_DOCS_DIR}/completion
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli_docs.py
      $<TARGET_FILE:takens_cli> ${PROJECT_VERSION} ${TAKENS_CLI_DOCS_DIR}
      --help2man ${TAKENS_HELP2MAN}
    COMMAND ${CMAKE_COMMAND} -E touch ${TAKENS_CLI_DOCS_DIR}/stamp
    DEPENDS takens_cli ${CMAKE_CURRENT_SOURCE_DIR}/cli_docs.py
    COMMENT "Man pages and bash completion from takens --help" VERBATIM)
  add_custom_target(takens_cli_docs ALL DEPENDS ${TAKENS_CLI_DOCS_DIR}/stamp)
  set_property(GLOBAL PROPERTY TAKENS_CLI_DOCS_DIR ${TAKENS_CLI_DOCS_DIR})
endif()
