# SPDX-License-Identifier: Apache-2.0
# find_package(Takens) with the app (and so sim) and drivers components (package.install_downstream).
cmake_minimum_required(VERSION 3.25)
project(takens_components LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(VERSION 0.1 CACHE STRING "version asked for")
set(COMPONENTS app drivers CACHE STRING "components asked for")
find_package(Takens ${VERSION} CONFIG REQUIRED COMPONENTS ${COMPONENTS})
add_executable(components components.cpp)
target_link_libraries(components PRIVATE Takens::app Takens::drivers)
