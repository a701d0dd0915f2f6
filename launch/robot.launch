<!-- The TurtleBot 2 on the robot: Kinect driver, visual odometry (front-end, estimator) and map server in one
     nodelet manager (`manager`, zero-copy from the driver to the map), plus robot_state_publisher with the URDF
     (from pipeline.launch), and with base:=true the Kobuki bridge in a process of its own (respawned), so a
     crash in the camera/VO/map manager never takes the base with it (kobuki_bridge/launch/kobuki_bridge.launch).
       roslaunch kinect_vo_bringup robot.launch                    Kinect only (handheld; VO owns odom -> base_footprint)
       roslaunch kinect_vo_bringup robot.launch base:=true         with the Kobuki (it owns odom -> base_footprint,
                                                                   VO publishes map -> odom)
       roslaunch kinect_vo_bringup robot.launch standin:=DIR       the stand-in Kinect on a TUM directory (no sensor)
     Real Kinect: run kinect_vo/scripts/setup_real_kinect.sh once (OpenNI2 plugin + udev rule). -->
<launch>
  <arg name="manager" default="robot_manager"/>
  <arg name="manager_threads" default="4"/>
  <arg name="base" default="false"/>               <!-- Kobuki bridge (its own process, never in `manager`) -->
  <arg name="port" default="/dev/kobuki"/>         <!-- the Kobuki's serial device (kobuki_bridge/udev) -->
  <arg name="config" default="default"/>           <!-- VO configuration: default, thesis, or a YAML file -->
  <arg name="map" default="true"/>                 <!-- octomap_sink/MapServer -->
  <arg name="landmark_map_file" default=""/>       <!-- a saved landmark map to localise in at start -->
  <arg name="out" default=""/>                     <!-- the only directory the save services write into ('': ~/.ros/kinect_vo) -->
  <arg name="rviz" default="false"/>
  <!-- Kinect. -->
  <arg name="device_uri" default=""/>              <!-- OpenNI2 URI; empty: the first device found -->
  <arg name="rgb_camera_info_url" default=""/>
  <arg name="time_offset" default="0.0"/>          <!-- [s] sensor-to-host latency taken off the stamps -->
  <!-- Stand-in Kinect instead of the sensor: a TUM-format directory, or "synthetic". -->
  <arg name="standin" default=""/>
  <arg name="standin_loop" default="true"/>
  <arg name="standin_lib" value="$(find kinect_vo)/standin_openni2"/>
  <arg name="use_standin" value="$(eval standin != '')"/>

  <include file="$(find kinect_vo_bringup)/launch/pipeline.launch">
    <!-- The stand-in needs the manager's environment: OpenNI2 then loads only the stand-in plugin. -->
    <env if="$(arg use_standin)" name="LD_LIBRARY_PATH"
         value="$(eval arg('standin_lib') + ((':' + optenv('LD_LIBRARY_PATH')) if optenv('LD_LIBRARY_PATH') else ''))"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_DATASET" value="$(arg standin)"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_LOOP" value="$(eval '1' if standin_loop else '0')"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="manager_threads" value="$(arg manager_threads)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="landmark_map_file" value="$(arg landmark_map_file)"/>
    <arg name="output_directory" value="$(arg out)"/>
    <arg name="publish_map_to_odom" value="$(arg base)"/>
  </include>

  <include file="$(find kinect_vo_bringup)/launch/kinect_driver.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="standalone_manager" value="false"/>
    <arg name="device_uri" value="$(arg device_uri)"/>
    <arg name="rgb_camera_info_url" value="$(arg rgb_camera_info_url)"/>
    <arg name="time_offset" value="$(arg time_offset)"/>
  </include>

  <include if="$(arg base)" file="$(find kobuki_bridge)/launch/kobuki_bridge.launch">
    <arg name="port" value="$(arg port)"/>
  </include>

  <include if="$(arg rviz)" file="$(find kinect_vo_bringup)/launch/rviz.launch"/>
</launch>
