<?xml version="1.0"?>
<package format="2">
  <name>octomap_sink</name>
  <version>0.1.0</version>
  <description>
    Probabilistic 3D occupancy map (OctoMap) fed with depth-camera clouds: ray-cast insertion,
    2D projection in a height window, occupied cells for rviz, coarse copies for progressive
    transfer, and Octomap-message / .bt / .ot serialisation. The core library has no ROS
    dependency; the nodelet octomap_sink/MapServer wires it to topics (octomap_server's output
    names), services and parameters.
  </description>
  <maintainer email="kinect_vo@example.org">kinect_vo maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>liboctomap-dev</depend>
  <depend>eigen</depend>
  <!-- only the benchmark reads depth PNGs -->
  <build_depend>libopencv-dev</build_depend>
  <!-- the insertion benchmark compares PCL's PointCloud2 conversion and VoxelGrid with the map's own -->
  <build_depend>libpcl-all-dev</build_depend>
  <build_depend>pcl_conversions</build_depend>

  <!-- ROS layer: conversions and the MapServer nodelet -->
  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>message_filters</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>diagnostic_updater</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>kinect_vo_msgs</depend>

  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rospy</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
