# SPDX-License-Identifier: Apache-2.0
# Takens::app: what the host tools do with motion and logs: the paper's evaluation (eval.hpp),
# the streaming methods behind one interface (forecaster.hpp) and the replay of logs through them
# (replay.hpp) over the stream runner that `takens anticipate` shares (stream_runner.hpp). Used by `takens eval`, `takens replay`, `takens anticipate`, the Python module.
find_package(Threads REQUIRED)
# The published results beside the benchmark (data/published/h36m-mpjpe.csv) compiled in, so the
# program needs no data folder at run time; the CSV stays the one place they are written.
set(published_csv ${PROJECT_SOURCE_DIR}/data/published/h36m-mpjpe.csv)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${published_csv})
file(READ ${published_csv} TAKENS_PUBLISHED_MPJPE_CSV)
configure_file(src/published_mpjpe.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/published_mpjpe.cpp @ONLY)
# takens/app/version.hpp: project(VERSION), for `takens --version`, the Python module and the
# metadata of the files the program writes.
configure_file(include/takens/app/version.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/takens/app/version.hpp @ONLY)
add_library(takens_app STATIC
  src/eval.cpp
  src/eval_check.cpp
  src/mpjpe.cpp
  src/prior.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/published_mpjpe.cpp
  src/replay.cpp
  src/stream_runner.cpp
)
add_library(Takens::app ALIAS takens_app)
set_target_properties(takens_app PROPERTIES EXPORT_NAME app POSITION_INDEPENDENT_CODE ON)
target_include_directories(takens_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include> $<INSTALL_INTERFACE:include>)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)  # the prior file's CRC-32
target_link_libraries(takens_app PUBLIC Takens::core Takens::sim
  PRIVATE Threads::Threads $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> ZLIB::ZLIB
  $<BUILD_INTERFACE:takens_warnings>)
