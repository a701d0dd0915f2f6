# The dataset recorder (kinect_vo/dataset_recorder): Kinect topics plus the base's odometry -> a TUM-format
# directory with odometry.txt, written by the core's TumDatasetWriter (tum_dataset.h). Its rostest records
# synthetic frames and reads the dataset back.
#
# include()d from kinect_vo/CMakeLists.txt after kinect_vo_nodelets is defined (the recorder converts messages
# with the package's one conversions file, which that library holds). Catkin components it needs (in
# ${catkin_LIBRARIES}): roscpp message_filters sensor_msgs nav_msgs geometry_msgs.

# kinect_vo's folder, without '..' (add_rostest names the result file after the path below it).
get_filename_component(RECORDER_PKG_DIR ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)

add_executable(dataset_recorder ${RECORDER_PKG_DIR}/src/recorder/dataset_recorder_node.cpp)
target_include_directories(dataset_recorder SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(dataset_recorder kinect_vo_nodelets kinect_vo_core ${catkin_LIBRARIES})
add_dependencies(dataset_recorder ${catkin_EXPORTED_TARGETS})
install(TARGETS dataset_recorder RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(${RECORDER_PKG_DIR}/test/recorder/recorder.test DEPENDENCIES dataset_recorder)
endif()
