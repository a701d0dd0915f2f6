<?xml version="1.0"?>
<package format="2">
  <name>kinect_vo</name>
  <version>0.1.0</version>
  <description>
    Feature-based RGB-D visual odometry for a Kinect v1 (depth crop mask, CLAHE on L, ORB, distance-filtered
    matching, modified RANSAC on 3D-3D correspondences, frame-to-local-model matching, static gating):
    a ROS-free core library, an offline runner, an evaluation tool, nodelets (FeatureFrontend,
    PoseEstimator, DatasetPlayer) that run it in one nodelet manager with zero-copy messages, and a
    recorder of TUM-format datasets (camera frames plus the base's odometry).
  </description>
  <maintainer email="dev@kinect-vo.invalid">kinect_vo developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>python3-catkin-pkg</build_depend>

  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>libceres-dev</depend>
  <depend>libpcl-all-dev</depend>
  <depend>urdfdom</depend>  <!-- the camera mount from a URDF file offline (kinect_vo_offline, option urdf) -->

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>message_filters</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>kinect_vo_msgs</depend>
  <!-- the offline runner's map stage links its ROS-free core -->
  <depend>octomap_sink</depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>python3-opencv</test_depend>

  <depend>image_transport</depend>
  <depend>camera_info_manager</depend>
  <depend>libopenni2-dev</depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <nodelet plugin="${prefix}/driver_plugins.xml"/>
  </export>
</package>
