<!-- rviz with the kinect_vo view: camera image, TF, path, landmarks, occupied cells and the projected map. -->
<launch>
  <arg name="config" default="$(find kinect_vo_bringup)/rviz/kinect_vo.rviz"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config)"/>
</launch>
