#pragma once
// The visual odometry front to back in one object: FeatureFrontend then PoseEstimator, in the caller's
// thread. No ROS; one instance per camera; not thread-safe.

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/tracking_types.h"

namespace kinect_vo {

class VisualOdometry {
 public:
  explicit VisualOdometry(const VoConfig& config = VoConfig::defaults());

  /// Processes one frame and returns its state and pose. Never throws on bad input: an unusable frame comes
  /// back REJECTED with a reason, and the pose stays where it was.
  /// `motion_prior`: the camera's motion since the previous frame from another sensor, used on frames without
  /// a measurement (see PoseEstimator::estimate).
  FrameResult process(const RgbdFrame& frame, const Eigen::Isometry3d* motion_prior = nullptr);

  /// See PoseEstimator::setPlanarFrames.
  void setPlanarFrames(const Eigen::Isometry3d& ground_T_world, const Eigen::Isometry3d& base_T_camera) {
    estimator_.setPlanarFrames(ground_T_world, base_T_camera);
  }

  /// Forgets the map and the pose; the next good frame starts a new trajectory at identity.
  void reset() { estimator_.reset(); }

  const VoConfig& config() const { return estimator_.config(); }
  const LandmarkMap& map() const { return estimator_.map(); }
  const Eigen::Isometry3d& pose() const { return estimator_.pose(); }
  bool initialised() const { return estimator_.initialised(); }

  /// The front-end output of the last processed frame (features, organised cloud).
  const FrameFeatures& lastFrame() const { return frame_; }

 private:
  FeatureFrontend frontend_;
  PoseEstimator estimator_;
  FrameFeatures frame_;
};

}  // namespace kinect_vo
