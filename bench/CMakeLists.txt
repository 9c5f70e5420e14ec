# SPDX-License-Identifier: Apache-2.0
# takens_bench: Google Benchmark binaries. Figures go into docs/results.md with the machine they
# ran on.
find_package(benchmark REQUIRED)
# The clone's paths in one generated file (paths.cpp.in), not on every compile line.
configure_file(paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/bench_paths.cpp @ONLY)
add_executable(takens_bench bench_main.cpp bench_stream.cpp bench_replay.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/bench_paths.cpp)
target_include_directories(takens_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(takens_bench PRIVATE Takens::core Takens::app benchmark::benchmark)

# The perf guard (bench/perf_guard.py): the streaming cores against the same run's plain refit
# and against each other, ratios only; alone (RUN_SERIAL), so the suite's other tests do not
# share its two cores. ~5 s.
if(TAKENS_BUILD_TESTS)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_test(NAME perf.guard
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/perf_guard.py
      $<TARGET_FILE:takens_bench>)
  set_tests_properties(perf.guard PROPERTIES LABELS perf RUN_SERIAL TRUE TIMEOUT 120)
endif()
