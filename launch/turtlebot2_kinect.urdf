<?xml version="1.0"?>
<!-- TurtleBot 2 (Kobuki base) with a Kinect v1, plain URDF (no xacro). Frames per REP-105 / REP-103; the camera
     mount is the thesis's (C1-C3): base_footprint -> base_link z 0.0102 m; base_link -> camera_rgb_frame
     (-0.087, -0.0125, 0.287) m; camera_rgb_frame -> camera_depth_frame (0, 0.025, 0) m; each camera frame ->
     its optical frame rpy (-pi/2, 0, -pi/2). Visual shapes are approximate and only for rviz. -->
<robot name="turtlebot2_kinect">
  <material name="kobuki_grey"><color rgba="0.25 0.25 0.25 1.0"/></material>
  <material name="kinect_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="plate_white"><color rgba="0.85 0.85 0.85 1.0"/></material>

  <!-- On the floor, below the base centre: what odometry moves. -->
  <link name="base_footprint"/>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.176" length="0.09"/></geometry>
      <material name="kobuki_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <geometry><cylinder radius="0.16" length="0.006"/></geometry>
      <material name="plate_white"/>
    </visual>
  </link>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.0102" rpy="0 0 0"/>
  </joint>

  <link name="camera_rgb_frame">
    <visual>
      <!-- The Kinect's housing: the colour camera sits 0.0125 m right of its centre line. -->
      <origin xyz="-0.02 0.0125 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.28 0.05"/></geometry>
      <material name="kinect_black"/>
    </visual>
  </link>
  <joint name="camera_rgb_joint" type="fixed">
    <parent link="base_link"/>
    <child link="camera_rgb_frame"/>
    <origin xyz="-0.087 -0.0125 0.287" rpy="0 0 0"/>
  </joint>

  <link name="camera_rgb_optical_frame"/>
  <joint name="camera_rgb_optical_joint" type="fixed">
    <parent link="camera_rgb_frame"/>
    <child link="camera_rgb_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <link name="camera_depth_frame"/>
  <joint name="camera_depth_joint" type="fixed">
    <parent link="camera_rgb_frame"/>
    <child link="camera_depth_frame"/>
    <origin xyz="0 0.025 0" rpy="0 0 0"/>
  </joint>

  <link name="camera_depth_optical_frame"/>
  <joint name="camera_depth_optical_joint" type="fixed">
    <parent link="camera_depth_frame"/>
    <child link="camera_depth_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
