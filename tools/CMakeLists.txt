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
