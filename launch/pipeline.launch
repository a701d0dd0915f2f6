<!-- The visual odometry graph in one nodelet manager: kinect_vo/FeatureFrontend -> kinect_vo/PoseEstimator
     (+ octomap_sink/MapServer with map:=true), and robot_state_publisher with the TurtleBot 2 URDF.
     Included by playback.launch and dataset.launch; they load their source into the same manager. -->
<launch>
  <arg name="manager" default="vo_manager"/>
  <arg name="manager_threads" default="4"/>         <!-- nodelet manager worker threads -->
  <arg name="manager_required" default="false"/>
  <arg name="config" default="default"/>            <!-- VO configuration: default, thesis, or a YAML file -->
  <arg name="image_transport" default="raw"/>       <!-- raw | compressed (JPEG colour, PNG depth) -->
  <arg name="publish_map_to_odom" default="false"/> <!-- true when a base publishes odom -> base_footprint -->
  <arg name="map" default="true"/>                  <!-- load octomap_sink/MapServer (if it is not installed, only it fails) -->
  <arg name="landmark_map_file" default=""/>        <!-- a saved landmark map to localise in at start -->
  <arg name="output_directory" default=""/>         <!-- the only directory the save services write into; empty: the nodelets' default -->
  <arg name="map_resolution" default="0.10"/>       <!-- [m] voxel edge of the map server's map -->
  <arg name="debug_addresses" default="false"/>     <!-- publish message addresses (zero-copy test) -->
  <!-- The back-end (when the configuration has it on) in the frame's callback instead of on its own thread:
       deterministic, so a lock-step run equals the offline runner in its sequential mode. -->
  <arg name="backend_inline" default="false"/>
  <arg name="backend" default=""/>                  <!-- true | false: backend/enabled over the configuration's; '': as it says -->
  <arg name="robot_state_publisher" default="true"/>
  <arg name="fixed_frame" value="$(eval 'map' if publish_map_to_odom else 'odom')"/>

  <!-- Every parameter with its default and unit: kinect_vo/config/nodelets.yaml. -->
  <rosparam file="$(find kinect_vo)/config/nodelets.yaml" command="load"/>

  <group if="$(arg robot_state_publisher)">
    <param name="robot_description" textfile="$(find kinect_vo_bringup)/launch/turtlebot2_kinect.urdf"/>
    <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>
  </group>

  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"
        required="$(arg manager_required)">
    <param name="num_worker_threads" value="$(arg manager_threads)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="feature_frontend" output="screen"
        args="load kinect_vo/FeatureFrontend $(arg manager)">
    <param name="config" value="$(arg config)"/>
    <param name="image_transport" value="$(arg image_transport)"/>
    <param name="debug/publish_addresses" value="$(arg debug_addresses)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="pose_estimator" output="screen"
        args="load kinect_vo/PoseEstimator $(arg manager)">
    <param name="config" value="$(arg config)"/>
    <param name="publish_map_to_odom" value="$(arg publish_map_to_odom)"/>
    <param name="landmark_map_file" value="$(arg landmark_map_file)"/>
    <param name="debug/publish_addresses" value="$(arg debug_addresses)"/>
    <param name="backend/inline" value="$(arg backend_inline)"/>
    <param if="$(eval backend != '')" name="backend/enabled" value="$(arg backend)"/>
    <param if="$(eval output_directory != '')" name="output_directory" value="$(arg output_directory)"/>
  </node>

  <!-- Written by another package; with map:=true and the package missing, only this loader fails. -->
  <node if="$(arg map)" pkg="nodelet" type="nodelet" name="map_server" output="screen"
        args="load octomap_sink/MapServer $(arg manager)">
    <param name="frame_id" value="$(arg fixed_frame)"/>
    <param name="resolution" value="$(arg map_resolution)"/>
    <param if="$(eval output_directory != '')" name="output_directory" value="$(arg output_directory)"/>
  </node>
</launch>
