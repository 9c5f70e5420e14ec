# SPDX-License-Identifier: Apache-2.0
# Takens::sim: motion capture in (Human3.6M, BVH, Xsens MTw text exports), simulated
# accelerometers out, written in the accelerometer log format (log.hpp) that `takens record` also
# writes; the host layers' one exception type (Failure, motion.hpp).
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)
add_library(takens_sim STATIC
  src/h36m.cpp
  src/hdf5_lazy.cpp
  src/motion.cpp
  src/bvh.cpp
  src/accelerometer.cpp
  src/log.cpp
  src/output_file.cpp
  src/text_file.cpp
  src/xsens_text.cpp
)
add_library(Takens::sim ALIAS takens_sim)
# PIC: a static library a shared object (the Python module, a consumer's plug-in) can link.
set_target_properties(takens_sim PROPERTIES EXPORT_NAME sim POSITION_INDEPENDENT_CODE ON)
target_include_directories(takens_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(takens_sim PRIVATE ${HDF5_INCLUDE_DIRS})
# HDF5 is loaded on first use (src/hdf5_lazy.cpp), by the SONAME of the library found here:
# linked, it would load tens of shared libraries (libcurl, TLS, Kerberos) at every start. The
# SONAME is the name of the link ldconfig keeps beside the real file (libhdf5_serial.so.103 ->
# libhdf5_serial.so.103.3.1): the real file's name up to its major version, checked to be a link
# to that same file, so no tool reads the ELF header at configure time.
list(GET HDF5_C_LIBRARIES 0 takens_hdf5_lib)
file(REAL_PATH "${takens_hdf5_lib}" takens_hdf5_real)
get_filename_component(takens_hdf5_dir "${takens_hdf5_real}" DIRECTORY)
get_filename_component(takens_hdf5_name "${takens_hdf5_real}" NAME)
string(REGEX MATCH "^.+\\.so\\.[0-9]+" takens_hdf5_soname "${takens_hdf5_name}")
set(takens_hdf5_link_real "")
if(takens_hdf5_soname AND EXISTS "${takens_hdf5_dir}/${takens_hdf5_soname}")
  file(REAL_PATH "${takens_hdf5_dir}/${takens_hdf5_soname}" takens_hdf5_link_real)
endif()
if(NOT takens_hdf5_link_real STREQUAL takens_hdf5_real)
  message(FATAL_ERROR "no SONAME link (<name>.so.<major>) to ${takens_hdf5_real} beside it")
endif()
target_compile_definitions(takens_sim PRIVATE TAKENS_HDF5_SONAME="${takens_hdf5_soname}")
target_link_libraries(takens_sim PUBLIC Takens::core
  PRIVATE ${CMAKE_DL_LIBS} Threads::Threads $<BUILD_INTERFACE:takens_warnings>)
