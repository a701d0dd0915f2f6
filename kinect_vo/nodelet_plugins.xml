<library path="lib/libkinect_vo_nodelets">
  <class name="kinect_vo/FeatureFrontend" type="kinect_vo::FeatureFrontendNodelet" base_class_type="nodelet::Nodelet">
    <description>Colour + registered depth (+ camera_info) -> depth mask, CLAHE, organised cloud, ORB -> vo/feature_frame and vo/cloud.</description>
  </class>
  <class name="kinect_vo/PoseEstimator" type="kinect_vo::PoseEstimatorNodelet" base_class_type="nodelet::Nodelet">
    <description>vo/feature_frame -> local model, matching, RANSAC, gating -> TF, vo/odometry, vo/path, vo/status, vo/landmarks, vo/camera_pose; reset and save services.</description>
  </class>
  <class name="kinect_vo/DatasetPlayer" type="kinect_vo::DatasetPlayerNodelet" base_class_type="nodelet::Nodelet">
    <description>Publishes a TUM-format directory (with dataset.yaml, optional odometry.txt) as Kinect camera topics at a chosen rate.</description>
  </class>
</library>
