# The `takens` command-line program: one binary, one source file per subcommand.
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(takens
  takens/main.cpp
  takens/output.cpp
  takens/cmd_eval.cpp
  takens/cmd_simulate.cpp
  takens/cmd_replay.cpp
)
target_link_libraries(takens PRIVATE takens::core takens::sim CLI11::CLI11 Threads::Threads
  nlohmann_json::nlohmann_json takens_warnings)
# `takens --version` prints project(VERSION) of the top CMakeLists.txt.
target_compile_definitions(takens PRIVATE TAKENS_VERSION="${PROJECT_VERSION}")
if(TARGET takens::drivers)
  target_link_libraries(takens PRIVATE takens::drivers takens::sinks)
  target_compile_definitions(takens PRIVATE TAKENS_HAVE_DRIVERS=1)
  # The live-device subcommands (issue 5): devices, record, anticipate, fake-device.
  target_sources(takens PRIVATE
    takens/live.cpp
    takens/cmd_devices.cpp
    takens/cmd_record.cpp
    takens/cmd_anticipate.cpp
    takens/cmd_fake_device.cpp
  )
endif()
