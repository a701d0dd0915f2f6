#pragma once
// The back half of the visual odometry: local model extraction, matching, RANSAC, static gating, and the
// landmark map with the pose vector. One instance per trajectory; not thread-safe.

#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/rigid_ransac.h"
#include "kinect_vo/tracking_types.h"
#include "kinect_vo/vo_config.h"

namespace kinect_vo {

class PoseEstimator {
 public:
  explicit PoseEstimator(const VoConfig& config = VoConfig::defaults());

  /// Estimates the camera pose for one front-end result. Frames the front-end marked unusable come back
  /// REJECTED or LOST with its reason, and the pose stays where it was.
  FrameResult estimate(const FrameFeatures& frame);

  /// Forgets the map and the pose; the next good frame starts a new trajectory at identity.
  void reset();

  const VoConfig& config() const { return config_; }
  const LandmarkMap& map() const { return map_; }
  const Eigen::Isometry3d& pose() const { return pose_; }
  bool initialised() const { return map_.poseCount() > 0; }

 private:
  VoConfig config_;
  RigidRansac ransac_;
  LandmarkMap map_;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
  bool lost_ = false;

  LocalModel model_;
  std::vector<DescriptorMatch> matches_;
  std::vector<Eigen::Vector3f> src_, dst_;
  std::vector<int> matched_landmark_;
};

}  // namespace kinect_vo
