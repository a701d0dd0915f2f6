<!-- A TUM-format directory (with dataset.yaml) through the visual odometry graph, as a simulated Kinect:
       roslaunch kinect_vo_bringup dataset.launch dataset:=DIR out:=DIR [rate:=30] [loop:=true loop_count:=N]
     Time is the dataset's (the player publishes /clock; use_sim_time:=false: wall time, frames stamped now). With out set, the run ends when the data ends and leaves
     trajectory.txt (TUM, camera optical frame in odom), landmarks.pcd/.desc, status.csv, summary.json and, with
     the map server, map.bt in out. -->
<launch>
  <arg name="dataset"/>
  <arg name="out" default=""/>
  <arg name="rate" default="30"/>                <!-- [Hz] simulated sensor rate -->
  <arg name="start" default="0"/>
  <arg name="end" default="-1"/>
  <arg name="loop" default="false"/>
  <arg name="loop_count" default="0"/>
  <arg name="preload" default="false"/>
  <arg name="depth_encoding" default="16UC1"/>   <!-- 16UC1 [mm] | 32FC1 [m] -->
  <arg name="config" default="default"/>
  <arg name="map" default="true"/>
  <arg name="landmark_map_file" default=""/>     <!-- landmarks.pcd of an earlier run: localise in it at start -->
  <arg name="rviz" default="false"/>
  <arg name="expected_frames" default="0"/>      <!-- frames in the input, for the dropped-frame figure (0: unknown) -->
  <arg name="manager" default="vo_manager"/>
  <!-- true: the dataset's time (the player publishes /clock); false: wall time, frames stamped now. -->
  <arg name="use_sim_time" default="true"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <include file="$(find kinect_vo_bringup)/launch/pipeline.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="landmark_map_file" value="$(arg landmark_map_file)"/>
    <arg name="output_directory" value="$(arg out)"/>
  </include>

  <node pkg="nodelet" type="nodelet" name="dataset_player" output="screen"
        args="load kinect_vo/DatasetPlayer $(arg manager)">
    <param name="dataset" value="$(arg dataset)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="start" value="$(arg start)"/>
    <param name="end" value="$(arg end)"/>
    <param name="loop" value="$(arg loop)"/>
    <param name="loop_count" value="$(arg loop_count)"/>
    <param name="preload" value="$(arg preload)"/>
    <param name="depth_encoding" value="$(arg depth_encoding)"/>
    <param name="stamps" value="$(eval 'dataset' if use_sim_time else 'now')"/>
    <param name="publish_clock" value="$(arg use_sim_time)"/>
  </node>

  <node if="$(eval out != '')" pkg="kinect_vo_bringup" type="run_recorder.py" name="run_recorder"
        output="screen" required="true">
    <param name="out" value="$(arg out)"/>
    <param name="save_map" value="$(arg map)"/>
    <param name="expected_frames" value="$(arg expected_frames)"/>
    <param name="done_topic" value="player/done"/>
  </node>

  <include if="$(arg rviz)" file="$(find kinect_vo_bringup)/launch/rviz.launch"/>
</launch>
