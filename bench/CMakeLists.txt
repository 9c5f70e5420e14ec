# takens_bench: Google Benchmark binaries. Figures go into the README with the machine they ran on.
find_package(benchmark REQUIRED)
add_executable(takens_bench bench_main.cpp bench_stream.cpp bench_replay.cpp)
target_link_libraries(takens_bench PRIVATE takens::core takens::app benchmark::benchmark)
target_compile_definitions(takens_bench PRIVATE TAKENS_SHARED_DATA="${TAKENS_SHARED_DATA}"
  TAKENS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
