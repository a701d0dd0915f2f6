<?xml version="1.0"?>
<package format="2">
  <name>kinect_vo_msgs</name>
  <version>0.1.0</version>
  <description>
    Messages and services of the kinect_vo package set: the feature frame the front-end hands to the pose
    estimator, the visual odometry status, an OctoMap message with the layout of octomap_msgs/Octomap, and
    the services to save files and fetch the map.
  </description>
  <maintainer email="dev@kinect-vo.invalid">kinect_vo developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
