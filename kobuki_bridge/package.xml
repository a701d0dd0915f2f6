<?xml version="1.0"?>
<package format="2">
  <name>kobuki_bridge</name>
  <version>0.1.0</version>
  <description>
    Kobuki base bridge: a ROS-free serial protocol, odometry and motion-command core, a nodelet
    (odometry with gyro heading, TF, IMU, sensors, diagnostics, cmd_vel with watchdog, motion
    commands as an action), a simulator that speaks the real bytes on a pseudo-terminal, a keyboard
    teleop node. (The TUM-format RGB-D recorder is kinect_vo's dataset_recorder.)
  </description>
  <maintainer email="dev@example.com">kinect_vo developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>

  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
