<!-- rviz with the kinect_vo view: camera image, TF, path, landmarks, the back-end's keyframes and loop edges,
     occupied cells and the projected map. fixed_frame: map (where the back-end's corrected path and loops are, and
     with a base the VO's fixed frame); odom for a handheld run with the back-end off (the thesis configuration),
     which publishes no map frame. -->
<launch>
  <arg name="config" default="$(find kinect_vo_bringup)/rviz/kinect_vo.rviz"/>
  <arg name="fixed_frame" default="map"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config) -f $(arg fixed_frame)"/>
</launch>
