cmake_minimum_required(VERSION 3.10)
project(octomap_sink)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

# The ROS layer (conversions, nodelet); the core below links none of it.
set(OCTOMAP_SINK_CATKIN_DEPS
  roscpp nodelet pluginlib message_filters dynamic_reconfigure diagnostic_updater
  std_msgs std_srvs geometry_msgs sensor_msgs nav_msgs visualization_msgs kinect_vo_msgs)
find_package(catkin REQUIRED COMPONENTS ${OCTOMAP_SINK_CATKIN_DEPS})
find_package(octomap REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

generate_dynamic_reconfigure_options(cfg/MapServer.cfg)

# Users (the nodelet, kinect_vo's offline runner) link octomap_sink_core and see OctoMap and
# Eigen through its headers, so both are exported. The message packages are exported for
# include/octomap_sink/ros/conversions.h.
catkin_package(
  INCLUDE_DIRS include
  LIBRARIES octomap_sink_core
  CATKIN_DEPENDS std_msgs geometry_msgs sensor_msgs nav_msgs visualization_msgs kinect_vo_msgs
  DEPENDS OCTOMAP EIGEN3
)

include_directories(include ${OCTOMAP_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIRS})

# ---- ROS-free core ------------------------------------------------------------------------
add_library(octomap_sink_core
  src/core/safe_files.cpp
  src/core/map_params.cpp
  src/core/occupancy_map.cpp
  src/core/occupancy_map_io.cpp
  src/core/tree_streams.cpp
  src/core/voxel_keys.cpp
  src/core/map_statistics.cpp
  src/core/keyframe_clouds.cpp
)
# Lets GCC vectorise the per-point pass (see voxel_keys.h); results are unchanged.
set_source_files_properties(src/core/voxel_keys.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
target_link_libraries(octomap_sink_core ${OCTOMAP_LIBRARIES})

# ---- ROS layer: messages <-> core types, and the nodelet -----------------------------------
add_library(octomap_sink_conversions src/ros/conversions.cpp)
target_include_directories(octomap_sink_conversions SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(octomap_sink_conversions octomap_sink_core ${catkin_LIBRARIES})
add_dependencies(octomap_sink_conversions ${catkin_EXPORTED_TARGETS})

# The map server nodelet only wires; its parameters and outputs sit beside it in src/ros/.
add_library(octomap_sink_nodelets src/nodelets/map_server_nodelet.cpp src/nodelets/map_server_services.cpp src/ros/map_server_settings.cpp
  src/ros/map_outputs.cpp)
target_link_libraries(octomap_sink_nodelets octomap_sink_conversions octomap_sink_core ${catkin_LIBRARIES})
add_dependencies(octomap_sink_nodelets ${PROJECT_NAME}_gencfg ${catkin_EXPORTED_TARGETS})

# ---- insertion benchmark (not a test: timing depends on the machine) ----------------------
# It also times the PointCloud2 paths PCL and sensor_msgs offer against convert::viewXyz, and
# pcl::VoxelGrid against insertCloud's own downsampling (PCL is used by the benchmark only).
find_package(PCL REQUIRED COMPONENTS common filters)
add_executable(octomap_sink_benchmark src/benchmark/insert_benchmark.cpp)
target_include_directories(octomap_sink_benchmark SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
target_link_libraries(octomap_sink_benchmark octomap_sink_conversions octomap_sink_core ${OpenCV_LIBS}
  ${PCL_COMMON_LIBRARIES} ${PCL_FILTERS_LIBRARIES})

# ---- tests ----------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  foreach(name MapParams OccupancyMap ProjectedMap CoarserCopy MapIo SafeFiles MapRobustness MapStatistics
               KeyframeClouds)
    catkin_add_gtest(octomap_sink_${name}Test test/core/${name}Test.cpp)
    target_link_libraries(octomap_sink_${name}Test octomap_sink_core GTest::gtest_main pthread)
  endforeach()

  # Conversions without a master; the nodelet's wiring with rostest.
  catkin_add_gtest(octomap_sink_ConversionsTest test/ros/ConversionsTest.cpp)
  target_link_libraries(octomap_sink_ConversionsTest octomap_sink_conversions GTest::gtest_main)

  find_package(rostest REQUIRED)
  foreach(name map_server map_server_lifecycle)
    add_rostest(test/ros/${name}.test DEPENDENCIES octomap_sink_nodelets)
  endforeach()
endif()

# ---- install --------------------------------------------------------------------------------
install(TARGETS octomap_sink_core octomap_sink_conversions octomap_sink_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_GLOBAL_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION}
)
install(TARGETS octomap_sink_benchmark
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
install(DIRECTORY include/${PROJECT_NAME}/
  DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION}
)
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
