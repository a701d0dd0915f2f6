#pragma once
// The back half of the visual odometry: local model extraction, matching, RANSAC, static gating, and the
// landmark map with the pose vector. One instance per trajectory; not thread-safe.

#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/pose_refiner.h"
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
  // Observations of every current match for the refiner (pixel, depth, world point).
  void buildObservations(const FrameFeatures& frame);
  // Matches the frame against model_ into matches_: guided by the predicted pose when enabled, else (or when
  // guidance finds too few) brute force.
  void matchToModel(const FrameFeatures& frame);

  VoConfig config_;
  RigidRansac ransac_;
  LandmarkMap map_;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
  /// Motion between the last two processed frames (world_T_previous^-1 * world_T_current), the
  /// constant-velocity guess for guided matching; identity after a loss.
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();
  bool lost_ = false;

  LocalModel model_;
  std::vector<DescriptorMatch> matches_;
  std::vector<Eigen::Vector3f> src_, dst_;
  std::vector<int> matched_landmark_;
  std::vector<PointObservation> observations_, inlier_observations_;
  std::vector<Eigen::Vector2f> query_pixels_, projected_;
};

}  // namespace kinect_vo
