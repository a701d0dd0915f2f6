<?xml version="1.0"?>
<package format="2">
  <name>kinect_vo_bringup</name>
  <version>0.1.0</version>
  <description>
    Bringup of the kinect_vo package set on a TurtleBot 2: launch files (one nodelet manager each), the URDF,
    the rviz configuration, the sample bag and its converter, the run recorder, and the regression and rostest
    suites.
  </description>
  <maintainer email="dev@kinect-vo.invalid">kinect_vo developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>kinect_vo</exec_depend>
  <exec_depend>kinect_vo_msgs</exec_depend>
  <exec_depend>nodelet</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <!-- The map server is optional: launch files load it with map:=true and work without it. -->
  <test_depend>kinect_vo</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>tf2_ros</test_depend>
  <!-- the simulated TurtleBot rostests run the Kobuki simulator -->
  <test_depend>kobuki_bridge</test_depend>
</package>
