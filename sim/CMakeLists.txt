# takens::sim: motion capture in (Human3.6M, BVH), simulated accelerometers out, logs.
find_package(HDF5 REQUIRED COMPONENTS C)
add_library(takens_sim STATIC
  src/h36m.cpp
  src/motion.cpp
  src/protocol.cpp
  src/replay.cpp
  src/bvh.cpp
  src/accelerometer.cpp
  src/log.cpp
  src/output_file.cpp
  src/xsens_text.cpp
)
add_library(takens::sim ALIAS takens_sim)
target_include_directories(takens_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(takens_sim PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(takens_sim PUBLIC takens::core PRIVATE ${HDF5_C_LIBRARIES} takens_warnings)
