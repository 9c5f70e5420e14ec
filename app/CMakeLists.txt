# Takens::app: what the host tools do with motion and logs: the paper's evaluation (eval.hpp),
# the streaming methods behind one interface (forecaster.hpp) and the replay of logs through them
# (replay.hpp) over the stream runner that `takens anticipate` shares (stream_runner.hpp). Used by `takens eval`, `takens replay`, `takens anticipate`, the Python module.
find_package(Threads REQUIRED)
add_library(takens_app STATIC
  src/eval.cpp
  src/eval_check.cpp
  src/replay.cpp
  src/stream_runner.cpp
)
add_library(takens::app ALIAS takens_app)
add_library(Takens::app ALIAS takens_app)
set_target_properties(takens_app PROPERTIES EXPORT_NAME app POSITION_INDEPENDENT_CODE ON)
target_include_directories(takens_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(takens_app PUBLIC takens::core takens::sim
  PRIVATE Threads::Threads $<BUILD_INTERFACE:takens_warnings>)
