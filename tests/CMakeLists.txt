# SPDX-License-Identifier: Apache-2.0
find_package(GTest REQUIRED)
include(GoogleTest)

# The clone's paths for data_path.hpp, in one generated file rather than on every test's compile
# line (see test_paths.cpp.in).
configure_file(test_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp @ONLY)
add_library(takens_test_paths OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_paths.cpp)
target_include_directories(takens_test_paths PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(takens_test_paths PRIVATE GTest::gtest)

# takens_add_test(NAME SOURCES... [LIBS ...] [TEST_FILTER expr]): one GoogleTest binary, its
# tests registered in CTest (TEST_FILTER: only those matching the GoogleTest filter).
function(takens_add_test name)
  cmake_parse_arguments(ARG "" "TEST_FILTER" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main takens_warnings takens_test_paths
    ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set(filter "")
  if(ARG_TEST_FILTER)
    set(filter TEST_FILTER ${ARG_TEST_FILTER})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ${filter})
endfunction()

takens_add_test(test_core SOURCES core/test_delay_embedding.cpp core/test_dmd.cpp
  core/test_dmd_operator.cpp core/test_baselines.cpp LIBS Takens::core)
takens_add_test(test_sim SOURCES sim/test_h36m.cpp LIBS Takens::app)
# Replay and the stream runner it shares with `takens anticipate`.
takens_add_test(test_app SOURCES app/test_replay.cpp app/test_stream_runner.cpp app/test_mpjpe.cpp
  app/test_prior.cpp
  LIBS Takens::app)
find_package(ZLIB REQUIRED)  # test_prior writes a version-1 prior file, CRC and all
target_link_libraries(test_app PRIVATE ZLIB::ZLIB)
# test_h36m writes small HDF5 files of the wrong shapes.
find_package(HDF5 REQUIRED COMPONENTS C)
target_include_directories(test_sim PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(test_sim PRIVATE ${HDF5_C_LIBRARIES})
takens_add_test(test_paper SOURCES paper/test_table4.cpp paper/test_replay_vs_eval.cpp
  LIBS Takens::app)
takens_add_test(test_robust_dmdd SOURCES core/test_robust_dmdd.cpp LIBS Takens::core)
# Its streaming form: equal to the batch at every origin, bad input.
takens_add_test(test_robust_anticipator SOURCES core/test_robust_anticipator.cpp LIBS Takens::core)
# The default, adaptive DMDd: the stream against the plain reference, its decisions.
takens_add_test(test_adaptive_anticipator SOURCES core/test_adaptive_anticipator.cpp
  LIBS Takens::core)
# The streaming anticipator: unit tests, the no-allocation proof, batch equivalence.
takens_add_test(test_anticipator SOURCES core/test_anticipator.cpp LIBS Takens::core)
# The prior gated with the adaptive DMDd and holding, against a plain reference.
takens_add_test(test_gated_anticipator SOURCES core/test_gated_anticipator.cpp LIBS Takens::core)
takens_add_test(test_no_alloc SOURCES core/test_no_alloc.cpp LIBS Takens::core)
# The sized cores and the span overloads.
takens_add_test(test_sized SOURCES core/test_sized.cpp LIBS Takens::core)
# The contract every streaming core keeps, one typed suite over all of them.
takens_add_test(test_stream_contract SOURCES core/test_stream_contract.cpp LIBS Takens::core)
target_compile_definitions(test_no_alloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
takens_add_test(test_stream_equivalence SOURCES paper/test_stream_equivalence.cpp LIBS Takens::app)
# The core without exceptions, RTTI or iostream, as the firmware builds it.
add_executable(nostd_check core/nostd_check.cpp)
target_link_libraries(nostd_check PRIVATE Takens::core takens_warnings)
target_compile_options(nostd_check PRIVATE -fno-exceptions -fno-rtti)
add_test(NAME core.nostd_check COMMAND nostd_check)
# Every public header clean under -Wconversion -Wsign-conversion -Wshadow -Werror as a user
# includes it (-I), the core's templates instantiated for float and double (headers_check.cpp).
set(header_dirs ${PROJECT_SOURCE_DIR}/lib/include)
foreach(part sim app drivers sinks)
  if(TARGET takens_${part})
    list(APPEND header_dirs ${PROJECT_SOURCE_DIR}/${part}/include)
  endif()
endforeach()
if(TARGET takens_app)
  list(APPEND header_dirs ${PROJECT_BINARY_DIR}/app/include)  # version.hpp
endif()
get_target_property(eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
add_test(NAME core.headers_warnings
  COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} "-DINCLUDE_DIRS=${header_dirs}"
    "-DSYSTEM_DIRS=${eigen_dirs}" -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/core/headers_check.cpp
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/headers_warnings
    -P ${CMAKE_CURRENT_SOURCE_DIR}/core/headers_warnings.cmake)
set_tests_properties(core.headers_warnings PROPERTIES TIMEOUT 900)
takens_add_test(test_sim_io SOURCES sim/test_bvh.cpp sim/test_accelerometer.cpp
  sim/test_log.cpp sim/test_xsens_text.cpp sim/test_float_accum.cpp LIBS Takens::app)

# The command-line program end to end.
takens_add_test(test_cli SOURCES cli/test_cli.cpp cli/test_outputs.cpp)
target_compile_definitions(test_cli PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(test_cli takens_cli)
# The trained prior on the real gait recordings end to end (convert, train, replay --prior).
takens_add_test(test_prior_gait SOURCES cli/test_prior_gait.cpp)
target_compile_definitions(test_prior_gait PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
add_dependencies(test_prior_gait takens_cli)
# The field's MPJPE benchmark end to end (writes its own small HDF5 takes).
takens_add_test(test_eval_mpjpe SOURCES cli/test_eval_mpjpe.cpp)
target_compile_definitions(test_eval_mpjpe PRIVATE TAKENS_BIN="$<TARGET_FILE:takens_cli>")
target_include_directories(test_eval_mpjpe PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(test_eval_mpjpe PRIVATE ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json)
add_dependencies(test_eval_mpjpe takens_cli)
add_test(NAME cli.main_job COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/main-job.sh
  ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/main-job)

if(TARGET takens_drivers AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/drivers/CMakeLists.txt)
  add_subdirectory(drivers)
endif()
if(TARGET takens_sinks)
  add_subdirectory(sinks)
endif()

# Packaging: install + find_package + pkg-config, and Takens as a subproject.
add_subdirectory(package)

# The repository itself: every source file names its licence (SPDX), every relative link of the
# Markdown files leads to a file and heading that exist.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME repo.spdx
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-spdx.py ${PROJECT_SOURCE_DIR})
add_test(NAME repo.links
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-links.py ${PROJECT_SOURCE_DIR})
