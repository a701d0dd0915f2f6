cmake_minimum_required(VERSION 3.10)
project(kinect_vo)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

# The ROS layer (nodelets, conversions) needs these; the core below needs none of them.
set(ROS_COMPONENTS roscpp nodelet pluginlib std_msgs std_srvs sensor_msgs nav_msgs geometry_msgs rosgraph_msgs
  diagnostic_msgs diagnostic_updater dynamic_reconfigure message_filters tf2 tf2_ros tf2_eigen kinect_vo_msgs
  image_transport camera_info_manager)
find_package(catkin REQUIRED COMPONENTS ${ROS_COMPONENTS})
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d)
find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/setup.py)
  catkin_python_setup()
endif()

generate_dynamic_reconfigure_options(cfg/FeatureFrontend.cfg cfg/PoseEstimator.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES kinect_vo_core kinect_vo_backend
  CATKIN_DEPENDS kinect_vo_msgs
  DEPENDS OpenCV
)

include_directories(include ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})

# ROS-free core: everything the visual odometry computes.
# Core sources and tests are globbed (re-checked at every build) so adding a core file needs no CMake edit.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp)
# octomap_sink's ROS-free core holds the project's one atomic file writer (safe_files.h) and the offline
# runner's map stage (octomap_sink does not depend on kinect_vo, so there is no cycle).
find_package(octomap_sink REQUIRED)
# urdfdom reads the camera mount from a URDF file (urdf_mount.cpp), as robot_state_publisher does for TF.
find_package(urdfdom REQUIRED)
add_library(kinect_vo_core ${CORE_SOURCES})
target_include_directories(kinect_vo_core SYSTEM PUBLIC ${octomap_sink_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
target_link_libraries(kinect_vo_core ${OpenCV_LIBS} yaml-cpp ${octomap_sink_LIBRARIES} ${urdfdom_LIBRARIES})
# PCL's PCD reader and writer for the landmark map (landmark_io.cpp only; no public header includes PCL).
find_package(PCL REQUIRED COMPONENTS common io)
target_include_directories(kinect_vo_core SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(kinect_vo_core ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})

# The back-end (pose graph, loop closure, bundle adjustment: Ceres) in a library of its own, so the VO core, its
# tools and the fuzz targets stay free of Ceres and glog. The Tracker owns a Backend, so the tracker and the
# staged pipeline that drives it live here too: whatever tracks links kinect_vo_backend.
find_package(Ceres REQUIRED)
# Back-end sources (src/backend/*.cpp) are globbed like the core's.
file(GLOB BACKEND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/backend/*.cpp)
add_library(kinect_vo_backend ${BACKEND_SOURCES})
target_link_libraries(kinect_vo_backend kinect_vo_core Ceres::ceres)

add_library(kinect_vo_map_stage src/tools/map_stage.cpp)
target_include_directories(kinect_vo_map_stage SYSTEM PUBLIC ${octomap_sink_INCLUDE_DIRS})
target_link_libraries(kinect_vo_map_stage kinect_vo_backend ${octomap_sink_LIBRARIES})

# CPU time of a pose-graph optimisation against graph size (synthetic circuits; prints a table).
add_executable(kinect_vo_pose_graph_bench src/tools/kinect_vo_pose_graph_bench.cpp)
target_link_libraries(kinect_vo_pose_graph_bench kinect_vo_backend)

# The loop detector's vocabulary from TUM-format directories, and its recall, precision and query time.
add_executable(kinect_vo_train_vocabulary src/tools/kinect_vo_train_vocabulary.cpp)
target_link_libraries(kinect_vo_train_vocabulary kinect_vo_core)
add_executable(kinect_vo_loop_index_bench src/tools/kinect_vo_loop_index_bench.cpp)
target_link_libraries(kinect_vo_loop_index_bench kinect_vo_backend)

add_executable(kinect_vo_offline src/tools/kinect_vo_offline.cpp src/tools/offline_options.cpp src/tools/offline_run.cpp
  src/tools/offline_outputs.cpp)
target_link_libraries(kinect_vo_offline kinect_vo_backend kinect_vo_map_stage)
# Where the back-end's vocabulary is when the configuration names none (config/loop_vocabulary.voc).
target_compile_definitions(kinect_vo_offline PRIVATE KINECT_VO_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

# OpenCV's RgbdOdometry for the real-time benchmark's speed ratio, when the contrib rgbd module is installed.
if(TARGET opencv_rgbd)
  add_executable(kinect_vo_rgbd_odometry_bench src/tools/kinect_vo_rgbd_odometry_bench.cpp)
  target_link_libraries(kinect_vo_rgbd_odometry_bench kinect_vo_core opencv_rgbd)
  set_target_properties(kinect_vo_rgbd_odometry_bench PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_BIN_DESTINATION})
else()
  message(STATUS "kinect_vo: OpenCV's rgbd module not found, kinect_vo_rgbd_odometry_bench not built")
endif()

# Prints configurations and regenerates config/*.yaml's key documentation from the schema (vo_schema.h).
add_executable(kinect_vo_config src/tools/kinect_vo_config.cpp)
target_link_libraries(kinect_vo_config kinect_vo_core)

# The offline tools go on PATH through devel/setup.bash (catkin adds devel/lib to PATH only for
# CATKIN_GLOBAL_BIN_DESTINATION), so install them there.
set_target_properties(kinect_vo_offline kinect_vo_config PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_BIN_DESTINATION})

# ROS layer: one conversions file, small helpers, one nodelet per file; all in one plugin library.
# The conversions are a library of their own, for both plugin libraries (nodelets, driver): a plugin library
# must not link another, or class_loader misses the factories of the one loaded as a dependency.
add_library(kinect_vo_conversions src/ros/conversions.cpp)
target_include_directories(kinect_vo_conversions SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kinect_vo_conversions kinect_vo_core ${catkin_LIBRARIES} ${OpenCV_LIBS})
add_dependencies(kinect_vo_conversions ${catkin_EXPORTED_TARGETS})

add_library(kinect_vo_nodelets
  src/ros/rgbd_input.cpp
  src/ros/stream_diagnostics.cpp
  src/ros/vo_params.cpp
  src/ros/lockstep_link.cpp
  src/nodelets/feature_frontend_nodelet.cpp
  src/nodelets/pose_estimator_nodelet.cpp
  src/nodelets/pose_estimator_services.cpp
  src/nodelets/dataset_player_nodelet.cpp
)
target_include_directories(kinect_vo_nodelets SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kinect_vo_nodelets kinect_vo_conversions kinect_vo_backend ${catkin_LIBRARIES} ${OpenCV_LIBS})
add_dependencies(kinect_vo_nodelets ${PROJECT_NAME}_gencfg ${catkin_EXPORTED_TARGETS})
# The save services write through octomap_sink's SafeFiles (one atomic writer, paths kept inside a directory).
target_include_directories(kinect_vo_nodelets SYSTEM PRIVATE ${octomap_sink_INCLUDE_DIRS})
target_link_libraries(kinect_vo_nodelets ${octomap_sink_LIBRARIES})

install(TARGETS kinect_vo_core kinect_vo_backend kinect_vo_conversions kinect_vo_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS kinect_vo_offline kinect_vo_config kinect_vo_pose_graph_bench kinect_vo_train_vocabulary
  kinect_vo_loop_index_bench RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/kinect_vo_evaluate)
  catkin_install_python(PROGRAMS scripts/kinect_vo_evaluate DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
endif()

if(CATKIN_ENABLE_TESTING)
  file(GLOB CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/core/*Test.cpp)
  catkin_add_gtest(kinect_vo_core_tests test/core/test_main.cpp ${CORE_TESTS})
  if(TARGET kinect_vo_core_tests)
    # TrackerTest and StagedPipelineTest: the tracker is in the back-end's library.
    target_link_libraries(kinect_vo_core_tests kinect_vo_backend)
    # VoSchemaTest compares config/*.yaml with the schema.
    target_compile_definitions(kinect_vo_core_tests PRIVATE KINECT_VO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    # LandmarkIoTest reads and writes PCD files with PCL's own functions (interchange both ways).
    target_include_directories(kinect_vo_core_tests SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_link_libraries(kinect_vo_core_tests ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
    # UrdfMountTest reads the robot description the launch files use (the sources may sit behind a link).
    get_filename_component(KINECT_VO_REAL_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR} REALPATH)
    target_compile_definitions(kinect_vo_core_tests PRIVATE
      KINECT_VO_TEST_URDF="${KINECT_VO_REAL_SOURCE_DIR}/../launch/turtlebot2_kinect.urdf")
  elseif(CI)  # catkin_add_gtest only warns without googletest
    message(FATAL_ERROR "kinect_vo: googletest not found: kinect_vo_core_tests would not be built")
  endif()

  # The back-end's optimisation (Ceres).
  file(GLOB BACKEND_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/backend/*.cpp)
  catkin_add_gtest(kinect_vo_backend_tests test/core/test_main.cpp ${BACKEND_TESTS})
  if(TARGET kinect_vo_backend_tests)
    target_link_libraries(kinect_vo_backend_tests kinect_vo_backend)
    target_compile_definitions(kinect_vo_backend_tests PRIVATE KINECT_VO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  elseif(CI)
    message(FATAL_ERROR "kinect_vo: googletest not found: kinect_vo_backend_tests would not be built")
  endif()

  # The offline runner's map stage, and the staged pipeline with it against the sequential path.
  catkin_add_gtest(kinect_vo_map_stage_test test/core/test_main.cpp test/tools/map_stage_test.cpp)
  if(TARGET kinect_vo_map_stage_test)
    target_include_directories(kinect_vo_map_stage_test PRIVATE src/tools test/core)
    target_link_libraries(kinect_vo_map_stage_test kinect_vo_map_stage)
  elseif(CI)
    message(FATAL_ERROR "kinect_vo: googletest not found: kinect_vo_map_stage_test would not be built")
  endif()

  # The conversions between messages and core types, without a master.
  catkin_add_gtest(kinect_vo_conversions_test test/core/test_main.cpp test/ros/ConversionsTest.cpp)
  if(TARGET kinect_vo_conversions_test)
    target_include_directories(kinect_vo_conversions_test SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(kinect_vo_conversions_test kinect_vo_conversions ${catkin_LIBRARIES})
  elseif(CI)
    message(FATAL_ERROR "kinect_vo: googletest not found: kinect_vo_conversions_test would not be built")
  endif()

  # The ROS parameters and dynamic_reconfigure (cfg/*.cfg) against the schema, without a master.
  catkin_add_gtest(kinect_vo_params_test test/core/test_main.cpp test/ros/VoParamsTest.cpp)
  if(TARGET kinect_vo_params_test)
    target_include_directories(kinect_vo_params_test SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(kinect_vo_params_test kinect_vo_nodelets ${catkin_LIBRARIES})
    add_dependencies(kinect_vo_params_test ${PROJECT_NAME}_gencfg)
  elseif(CI)
    message(FATAL_ERROR "kinect_vo: googletest not found: kinect_vo_params_test would not be built")
  endif()

  # Wiring tests of the nodelets: one rostest per .test file.
  find_package(rostest REQUIRED)
  file(GLOB ROS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/ros/*.test)
  foreach(t ${ROS_TESTS})
    add_rostest(${t} DEPENDENCIES kinect_vo_nodelets)
  endforeach()
endif()

if(CATKIN_ENABLE_TESTING)
  # The evaluation tool's tests (pure Python, no ROS).
  catkin_run_tests_target(pytest evaluate pytest-evaluate.xml
    COMMAND "/usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test/python --junitxml=${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-evaluate.xml"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()

# The Kinect driver nodelet, the stand-in OpenNI2 plugin and their tests.
include(cmake/kinect_driver.cmake)

# The dataset recorder (camera frames plus the base's odometry, in the TUM format) and its rostest.
include(cmake/recorder.cmake)
