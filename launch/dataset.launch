<!-- A TUM-format directory (with dataset.yaml) through the visual odometry graph, as a simulated Kinect:
       roslaunch kinect_vo_bringup dataset.launch dataset:=DIR out:=DIR [rate:=30] [loop:=true loop_count:=N]
                 [lockstep:=true] [backend:=true|false]
     lockstep:=true: the next frame goes out only when the graph is through with the last one (vo/status, and the
     map's acknowledgement of a tracked frame), so nothing drops; depth then travels as 32FC1 metres, lossless,
     and the graph sees exactly what the offline runner reads in its sequential mode (rate becomes a ceiling).
     Time is the dataset's (the player publishes /clock; use_sim_time:=false: wall time, frames stamped now). With out set, the run ends when the data ends and leaves
     trajectory.txt (TUM, camera optical frame in odom; with the back-end corrected, in map, and beside it
     trajectory_vo.txt, pose_graph.g2o, pose_graph_landmarks.txt), landmarks.pcd/.desc, status.csv, summary.json and,
     with the map server, map.bt in out. -->
<launch>
  <arg name="dataset"/>
  <arg name="out" default=""/>
  <arg name="output_directory" default="$(arg out)"/>  <!-- save services write only here ('': ~/.ros/kinect_vo) -->
  <arg name="rate" default="30"/>                <!-- [Hz] simulated sensor rate -->
  <arg name="start" default="0"/>
  <arg name="end" default="-1"/>
  <arg name="loop" default="false"/>
  <arg name="loop_count" default="0"/>
  <arg name="preload" default="false"/>
  <arg name="lockstep" default="false"/>         <!-- next frame only when the last one is through the graph -->
  <arg name="lockstep_timeout" default="10.0"/>  <!-- [s, wall] a frame not through by then is reported, the next one goes -->
  <arg name="depth_encoding" default="$(eval '32FC1' if lockstep else '16UC1')"/>   <!-- 16UC1 [mm] | 32FC1 [m] -->
  <arg name="map_resolution" default="0.10"/>    <!-- [m] voxel edge of the map (as the offline runner's map-resolution option) -->
  <arg name="config" default="default"/>
  <arg name="backend" default=""/>               <!-- true | false: the back-end on or off over the configuration's -->
  <arg name="map" default="true"/>
  <!-- Topics that must have a listener before the first lock-step frame (vo/status: besides the player). -->
  <arg name="lockstep_ready_topics"
       default="$(eval '[vo/feature_frame' + (', vo/cloud, vo/camera_pose' if map else '') + (', vo/status' if out != '' else '') + ']')"/>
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
    <arg name="backend" value="$(arg backend)"/>
    <arg name="map" value="$(arg map)"/>
    <arg name="landmark_map_file" value="$(arg landmark_map_file)"/>
    <arg name="output_directory" value="$(arg output_directory)"/>
    <arg name="map_resolution" value="$(arg map_resolution)"/>
    <!-- Lock-step runs the back-end inline: the same keyframes, loops and corrections as the offline runner. -->
    <arg name="backend_inline" value="$(arg lockstep)"/>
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
    <param name="lockstep" value="$(arg lockstep)"/>
    <param name="lockstep_timeout" value="$(arg lockstep_timeout)"/>
    <!-- The map server acknowledges each frame it took here (std_msgs/Header, the cloud's stamp). -->
    <param if="$(arg map)" name="lockstep_map_topic" value="map_server/frame_taken"/>
    <!-- Listening before the first frame: the estimator, the map server, the recorder. -->
    <rosparam param="lockstep_ready_topics" subst_value="true">$(arg lockstep_ready_topics)</rosparam>
  </node>

  <node if="$(eval out != '')" pkg="kinect_vo_bringup" type="run_recorder.py" name="run_recorder"
        output="screen" required="true">
    <param name="out" value="$(arg out)"/>
    <param name="save_map" value="$(arg map)"/>
    <param name="expected_frames" value="$(arg expected_frames)"/>
    <param name="done_topic" value="player/done"/>
    <!-- In lock-step a frame may wait up to lockstep_timeout: never end the run for quiet before that. -->
    <param name="idle_timeout" value="$(eval max(5.0, float(lockstep_timeout) + 5.0) if lockstep else 5.0)"/>
  </node>

  <include if="$(arg rviz)" file="$(find kinect_vo_bringup)/launch/rviz.launch"/>
</launch>
