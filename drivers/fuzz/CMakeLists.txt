# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets, one per decoder (clang only; see run.sh). The pure sources are compiled
# again here with the fuzzer and sanitizer instrumentation.
set(TAKENS_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
  -fno-sanitize-recover=all -g -O1)
add_library(takens_drivers_fuzzlib STATIC ${TAKENS_DRIVERS_PURE_SOURCES})
target_include_directories(takens_drivers_fuzzlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_compile_features(takens_drivers_fuzzlib PUBLIC cxx_std_20)
target_compile_options(takens_drivers_fuzzlib PRIVATE ${TAKENS_FUZZ_FLAGS})
foreach(name witmotion xbus hid suit)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE ${TAKENS_FUZZ_FLAGS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE takens_drivers_fuzzlib takens_warnings)
endforeach()
