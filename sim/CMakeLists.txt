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
add_library(takens::sim ALIAS takens_sim)
add_library(Takens::sim ALIAS takens_sim)
# PIC: a static library a shared object (the Python module, a consumer's plug-in) can link.
set_target_properties(takens_sim PROPERTIES EXPORT_NAME sim POSITION_INDEPENDENT_CODE ON)
target_include_directories(takens_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(takens_sim PRIVATE ${HDF5_INCLUDE_DIRS})
# HDF5 is loaded on first use (src/hdf5_lazy.cpp), by the SONAME of the library found here:
# linked, it would load about 35 shared libraries (libcurl, TLS, Kerberos) at every start.
list(GET HDF5_C_LIBRARIES 0 takens_hdf5_lib)
file(REAL_PATH "${takens_hdf5_lib}" takens_hdf5_real)
execute_process(COMMAND objdump -p "${takens_hdf5_real}" OUTPUT_VARIABLE takens_hdf5_dump)
string(REGEX MATCH "SONAME +([^ \n]+)" takens_hdf5_match "${takens_hdf5_dump}")
if(NOT CMAKE_MATCH_1)
  message(FATAL_ERROR "no SONAME found in ${takens_hdf5_real}")
endif()
target_compile_definitions(takens_sim PRIVATE TAKENS_HDF5_SONAME="${CMAKE_MATCH_1}")
target_link_libraries(takens_sim PUBLIC takens::core
  PRIVATE ${CMAKE_DL_LIBS} Threads::Threads $<BUILD_INTERFACE:takens_warnings>)
