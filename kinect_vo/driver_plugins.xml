<library path="lib/libkinect_vo_driver">
  <class name="kinect_vo/KinectDriver" type="kinect_vo::KinectDriverNodelet" base_class_type="nodelet::Nodelet">
    <description>Kinect v1 through OpenNI2: 640x480 at 30 Hz colour (rgb8) and depth registered to colour (16UC1 mm),
      paired by host time, on camera/rgb/image_raw, camera/depth_registered/image_raw and their camera_info;
      streams only while subscribed, reconnects after an unplug.</description>
  </class>
</library>
