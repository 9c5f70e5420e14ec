# SPDX-License-Identifier: Apache-2.0
# Throughput of each decoder (Google Benchmark): takens_bench_decoders.
find_package(benchmark REQUIRED)
add_executable(takens_bench_decoders bench_decoders.cpp)
target_link_libraries(takens_bench_decoders PRIVATE Takens::drivers benchmark::benchmark
  takens_warnings)
target_compile_definitions(takens_bench_decoders PRIVATE
  TAKENS_DRIVERS_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/drivers/data")
