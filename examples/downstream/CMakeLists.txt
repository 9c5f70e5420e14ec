# SPDX-License-Identifier: Apache-2.0
# A project that uses an installed Takens: cmake -S . -B build -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.25)
project(takens_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Takens 0.1 CONFIG REQUIRED COMPONENTS core)

add_executable(forecast forecast.cpp)
target_link_libraries(forecast PRIVATE Takens::core)
