<?xml version="1.0"?>
<package format="2">
  <name>kinect_vo_bringup</name>
  <version>0.1.0</version>
  <description>
    Bringup of the kinect_vo package set on a TurtleBot 2: launch files, rviz configuration, sample data
    and the regression test suite.
  </description>
  <maintainer email="dev@kinect-vo.invalid">kinect_vo developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>kinect_vo</exec_depend>
  <test_depend>kinect_vo</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
