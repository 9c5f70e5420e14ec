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
