<!-- A bag through the visual odometry graph, on the bag's clock:
       roslaunch kinect_vo_bringup playback.launch bag:=FILE out:=DIR
     The bag holds camera/rgb/image_raw/compressed (JPEG), camera/depth_registered/image_raw/compressedDepth
     (16-bit PNG [mm]) and camera/rgb/camera_info, like bags/tum_fr1_rpy_sample.bag (image_transport:=raw for raw
     image bags). With out set, the run ends when the bag ends and leaves trajectory.txt (TUM, camera optical frame
     in odom; with the back-end corrected, in map, with trajectory_vo.txt and the pose graph beside it),
     landmarks.pcd/.desc, status.csv, summary.json and, with the map server, map.bt in out. -->
<launch>
  <arg name="bag"/>
  <arg name="out" default=""/>
  <arg name="output_directory" default="$(arg out)"/>  <!-- save services write only here ('': ~/.ros/kinect_vo) -->
  <arg name="rate" default="1.0"/>               <!-- rosbag play speed factor -->
  <arg name="delay" default="2.0"/>              <!-- [s] rosbag play waits this long after advertising -->
  <arg name="loop" default="false"/>             <!-- rosbag play -l (time restarts: the estimator resets) -->
  <arg name="image_transport" default="compressed"/>
  <arg name="config" default="default"/>
  <arg name="backend" default=""/>               <!-- true | false: the back-end on or off over the configuration's -->
  <arg name="map" default="true"/>
  <arg name="landmark_map_file" default=""/>     <!-- landmarks.pcd of an earlier run: localise in it at start -->
  <arg name="publish_map_to_odom" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="expected_frames" default="0"/>      <!-- frames in the input, for the dropped-frame figure (0: unknown) -->
  <arg name="manager" default="vo_manager"/>

  <param name="/use_sim_time" value="true"/>

  <include file="$(find kinect_vo_bringup)/launch/pipeline.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="image_transport" value="$(arg image_transport)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="landmark_map_file" value="$(arg landmark_map_file)"/>
    <arg name="output_directory" value="$(arg output_directory)"/>
    <arg name="publish_map_to_odom" value="$(arg publish_map_to_odom)"/>
  </include>

  <node unless="$(arg loop)" pkg="rosbag" type="play" name="rosbag_play" output="log"
        args="--clock --quiet -d $(arg delay) -r $(arg rate) $(arg bag)"/>
  <node if="$(arg loop)" pkg="rosbag" type="play" name="rosbag_play" output="log"
        args="--clock --quiet -d $(arg delay) -r $(arg rate) -l $(arg bag)"/>

  <node if="$(eval out != '')" pkg="kinect_vo_bringup" type="run_recorder.py" name="run_recorder"
        output="screen" required="true">
    <param name="out" value="$(arg out)"/>
    <param name="save_map" value="$(arg map)"/>
    <param name="expected_frames" value="$(arg expected_frames)"/>
  </node>

  <include if="$(arg rviz)" file="$(find kinect_vo_bringup)/launch/rviz.launch"/>
</launch>
