# SPDX-License-Identifier: Apache-2.0
# A consumer that add_subdirectory()s Takens with nothing switched off (package.subproject).
cmake_minimum_required(VERSION 3.25)
project(takens_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(TAKENS_SOURCE "" CACHE PATH "Takens' source folder")
enable_testing()
add_subdirectory(${TAKENS_SOURCE} takens)
add_executable(consumer ${TAKENS_SOURCE}/examples/downstream/forecast.cpp)
target_link_libraries(consumer PRIVATE Takens::core)
add_test(NAME consumer.forecast COMMAND consumer)
