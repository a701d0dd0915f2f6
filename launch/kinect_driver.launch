<!-- The Kinect driver nodelet (kinect_vo/KinectDriver) in its own nodelet manager, or in an existing one:
       roslaunch kinect_vo_bringup kinect_driver.launch                         a real Kinect (first found)
       roslaunch kinect_vo_bringup kinect_driver.launch standin:=DIR            the stand-in Kinect on a TUM directory
       roslaunch kinect_vo_bringup kinect_driver.launch standin:=synthetic      the stand-in's synthetic scene
       roslaunch kinect_vo_bringup kinect_driver.launch manager:=M standalone_manager:=false   into manager M
     Publishes camera/rgb/image_raw (rgb8), camera/depth_registered/image_raw (16UC1 mm) and their camera_info,
     in camera_rgb_optical_frame, 640x480 at 30 Hz, only while subscribed.
     The stand-in needs the manager's environment (LD_LIBRARY_PATH selects its private OpenNI2 Drivers folder),
     so it works only with standalone_manager:=true here; robot.launch sets it on its own manager. -->
<launch>
  <arg name="manager" default="camera_manager"/>
  <arg name="standalone_manager" default="true"/>
  <arg name="device_uri" default=""/>              <!-- OpenNI2 URI (e.g. freenect://0); empty: the first device found -->
  <arg name="registration" default="true"/>        <!-- depth to colour registration in the device -->
  <arg name="rgb_camera_info_url" default=""/>     <!-- e.g. file://$(env HOME)/.ros/camera_info/kinect_rgb.yaml -->
  <arg name="depth_camera_info_url" default=""/>   <!-- used only without registration -->
  <arg name="time_offset" default="0.0"/>          <!-- [s] subtracted from the host arrival time of each pair -->
  <!-- Stand-in Kinect (tests, demos without the sensor). -->
  <arg name="standin" default=""/>                 <!-- a TUM-format directory, or "synthetic"; empty: a real Kinect -->
  <arg name="standin_loop" default="true"/>
  <arg name="standin_unplug_file" default=""/>     <!-- unplugged while this file exists (relative: to ROS_HOME) -->
  <arg name="standin_unplug_at" default="-1"/>     <!-- [s] after the driver loads: one timed unplug (-1: none) -->
  <arg name="standin_unplug_for" default="1"/>     <!-- [s] how long it lasts -->
  <arg name="standin_corrupt_every" default="0"/>  <!-- every Nth frame of each stream comes at the wrong size -->
  <arg name="standin_lib" value="$(find kinect_vo)/standin_openni2"/>
  <arg name="use_standin" value="$(eval standin != '')"/>

  <!-- cwd ROS_HOME (roslaunch's default, said here because standin_unplug_file is relative to it). -->
  <node if="$(arg standalone_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager"
        output="screen" cwd="ROS_HOME">
    <env if="$(arg use_standin)" name="LD_LIBRARY_PATH"
         value="$(eval arg('standin_lib') + ((':' + optenv('LD_LIBRARY_PATH')) if optenv('LD_LIBRARY_PATH') else ''))"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_DATASET" value="$(arg standin)"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_LOOP" value="$(eval '1' if standin_loop else '0')"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_UNPLUG_FILE" value="$(arg standin_unplug_file)"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_UNPLUG_AT" value="$(arg standin_unplug_at)"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_UNPLUG_FOR" value="$(arg standin_unplug_for)"/>
    <env if="$(arg use_standin)" name="KINECT_STANDIN_CORRUPT_EVERY" value="$(arg standin_corrupt_every)"/>
  </node>

  <node pkg="nodelet" type="nodelet" name="kinect_driver" args="load kinect_vo/KinectDriver $(arg manager)"
        output="screen">
    <!-- Every parameter, private, with its default:
         device_uri ""                            string: OpenNI2 URI; empty: the first device found
         registration true                        bool: depth to colour registration (off or unsupported: depth goes
                                                  to camera/depth/image_raw in depth_frame_id)
         rgb_frame_id camera_rgb_optical_frame    string
         depth_frame_id camera_depth_optical_frame  string: only without registration
         rgb_camera_info_url "", depth_camera_info_url ""  string: camera_info_manager URLs; empty or another size:
                                                  intrinsics from the stream's field of view, no distortion
         rgb_camera_name kinect_rgb, depth_camera_name kinect_depth  string: names in the calibration files
         pair_tolerance 0.01667                   double [s]: how far a pair's device-time difference may be from the
                                                  learned depth/colour phase
         time_offset 0.0                          double [s]: subtracted from the host arrival time (sensor latency)
         retry_period 1.0                         double [s]: between attempts to find the device
         frame_timeout 2.0                        double [s]: no frame for this long while streaming: reconnect
         diagnostics/min_rate 27, diagnostics/max_rate 33  double [Hz]: frequency status bounds -->
    <param name="device_uri" value="$(arg device_uri)"/>
    <param name="registration" value="$(arg registration)"/>
    <param name="rgb_camera_info_url" value="$(arg rgb_camera_info_url)"/>
    <param name="depth_camera_info_url" value="$(arg depth_camera_info_url)"/>
    <param name="time_offset" value="$(arg time_offset)"/>
  </node>
</launch>
