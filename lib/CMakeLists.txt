# SPDX-License-Identifier: Apache-2.0
# Takens::core: the DMDd core. Header-only, Eigen only, no I/O.
add_library(takens_core INTERFACE)
add_library(Takens::core ALIAS takens_core)
set_target_properties(takens_core PROPERTIES EXPORT_NAME core)
target_include_directories(takens_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(takens_core INTERFACE Eigen3::Eigen)
target_compile_features(takens_core INTERFACE cxx_std_20)
