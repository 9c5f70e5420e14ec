# Takens::sim: motion capture in (Human3.6M, BVH), simulated accelerometers out, logs.
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)
add_library(takens_sim STATIC
  src/h36m.cpp
  src/motion.cpp
  src/protocol.cpp
  src/replay.cpp
  src/bvh.cpp
  src/accelerometer.cpp
  src/log.cpp
  src/xsens_text.cpp
)
add_library(takens::sim ALIAS takens_sim)
add_library(Takens::sim ALIAS takens_sim)
# PIC: a static library a shared object (the Python module, a consumer's plug-in) can link.
set_target_properties(takens_sim PROPERTIES EXPORT_NAME sim POSITION_INDEPENDENT_CODE ON)
target_include_directories(takens_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(takens_sim PUBLIC takens::core
  PRIVATE $<BUILD_INTERFACE:HDF5::HDF5> Threads::Threads $<BUILD_INTERFACE:takens_warnings>)
# An installed libtakens_sim.a finds HDF5 through pkg-config (TakensConfig.cmake): FindHDF5 needs
# the C language enabled, which a C++ consumer may not have.
target_link_libraries(takens_sim PRIVATE $<INSTALL_INTERFACE:PkgConfig::TAKENS_HDF5>)
