cmake_minimum_required(VERSION 3.10)
project(kobuki_bridge)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(KOBUKI_BRIDGE_CATKIN_DEPS
  roscpp nodelet pluginlib tf2 tf2_ros nav_msgs sensor_msgs geometry_msgs std_msgs std_srvs
  rosgraph_msgs diagnostic_msgs diagnostic_updater actionlib actionlib_msgs)
find_package(catkin REQUIRED COMPONENTS ${KOBUKI_BRIDGE_CATKIN_DEPS} message_generation)

add_message_files(FILES SensorState.msg)
add_service_files(FILES Unplug.srv SetHazards.srv)
add_action_files(FILES Motion.action)
generate_messages(DEPENDENCIES std_msgs actionlib_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES kobuki_bridge_core kobuki_sim_core kobuki_bridge_conversions
  CATKIN_DEPENDS ${KOBUKI_BRIDGE_CATKIN_DEPS} message_runtime
)

include_directories(include ${catkin_INCLUDE_DIRS})

# ROS-free core: protocol, packet finder, odometry, motion commands, safety, serial port, driver logic.
add_library(kobuki_bridge_core
  src/core/payloads.cpp
  src/core/packet.cpp
  src/core/packet_finder.cpp
  src/core/velocity_command.cpp
  src/core/odometry.cpp
  src/core/motion_controller.cpp
  src/core/safety.cpp
  src/core/serial_port.cpp
  src/core/kobuki_driver.cpp
  src/core/stop_on_signal.cpp
)

# ROS-free simulated base (physics, error model, protocol, fault injection).
add_library(kobuki_sim_core src/sim/simulated_base.cpp)
target_link_libraries(kobuki_sim_core kobuki_bridge_core)

# Messages <-> core types (the package's one conversions file).
add_library(kobuki_bridge_conversions src/ros/conversions.cpp)
target_link_libraries(kobuki_bridge_conversions kobuki_bridge_core ${catkin_LIBRARIES})
add_dependencies(kobuki_bridge_conversions ${PROJECT_NAME}_generate_messages_cpp)

# The bridge nodelet only wires; its parameters, diagnostics and action goals sit beside it in src/ros/.
add_library(kobuki_bridge_nodelets src/nodelets/kobuki_bridge_nodelet.cpp src/ros/bridge_settings.cpp
  src/ros/bridge_diagnostics.cpp src/ros/motion_goals.cpp src/ros/base_state_publisher.cpp)
target_link_libraries(kobuki_bridge_nodelets kobuki_bridge_conversions kobuki_bridge_core ${catkin_LIBRARIES})
add_dependencies(kobuki_bridge_nodelets ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kobuki_sim src/sim/kobuki_sim_node.cpp)
target_link_libraries(kobuki_sim kobuki_sim_core ${catkin_LIBRARIES})
add_dependencies(kobuki_sim ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kobuki_teleop_key src/teleop/kobuki_teleop_key.cpp)
target_link_libraries(kobuki_teleop_key ${catkin_LIBRARIES})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)

  # Target names carry the package prefix: one CMake project holds every package of the workspace.
  foreach(core_test PacketTest PacketFinderTest VelocityCommandTest DiffDriveOdometryTest
                    MotionControllerTest SafetyTest SerialPortTest KobukiDriverTest StopOnSignalTest)
    catkin_add_gtest(kobuki_bridge_${core_test} test/core/${core_test}.cpp)
    target_link_libraries(kobuki_bridge_${core_test} kobuki_bridge_core gtest_main)
  endforeach()
  foreach(sim_test SimulatedBaseTest SquareCalibrationTest)
    catkin_add_gtest(kobuki_bridge_${sim_test} test/sim/${sim_test}.cpp)
    target_link_libraries(kobuki_bridge_${sim_test} kobuki_sim_core gtest_main)
  endforeach()
  catkin_add_gtest(kobuki_bridge_ConversionsTest test/ros/ConversionsTest.cpp)
  target_link_libraries(kobuki_bridge_ConversionsTest kobuki_bridge_conversions gtest_main)
  # The packet-parser fuzz target (test/fuzz/packet_parser_fuzzer.*) runs with every other one from
  # test/fuzz/run_fuzzers.sh, registered in the root package.

  # rostests with the simulator
  foreach(rostest_file square_gyro_vs_encoder watchdog reconnect corrupted_stream safety_and_firmware
                       stop_on_exit clock_backwards invalid_limits mute_feedback)
    add_rostest(test/rostest/${rostest_file}.test DEPENDENCIES kobuki_bridge_nodelets kobuki_sim)
  endforeach()
endif()

install(TARGETS kobuki_bridge_core kobuki_sim_core kobuki_bridge_conversions kobuki_bridge_nodelets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS kobuki_sim kobuki_teleop_key
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY config launch udev DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
