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

/// base_footprint -> camera optical frame of a camera `params.camera_height` above the floor, looking forward
/// (base x) and tilted down by `params.camera_pitch_deg` (optical z forward, x right, y down).
Eigen::Isometry3d planarMountFromParams(const PlanarParams& params);

/// The floor pose closest to `floor_T_base`: x, y and yaw kept, z, roll and pitch zero.
Eigen::Isometry3d projectToFloor(const Eigen::Isometry3d& floor_T_base);

class PoseEstimator {
 public:
  explicit PoseEstimator(const VoConfig& config = VoConfig::defaults());

  /// Estimates the camera pose for one front-end result. Frames the front-end marked unusable come back
  /// REJECTED or LOST with its reason, and the pose stays where it was.
  ///
  /// `motion_prior`, when given, is the camera's motion since the previous frame handed to estimate
  /// (previous_camera_T_camera [m]) measured by another sensor, e.g. the base's wheel odometry through the mount.
  /// It replaces "no motion" on frames without a measurement (LOST, REJECTED): the pose moves on by it, so a
  /// robot that keeps driving through a loss is looked for where it is, and the next measured motion continues
  /// from there. Tracked frames ignore it (the camera's own measurement wins).
  FrameResult estimate(const FrameFeatures& frame, const Eigen::Isometry3d* motion_prior = nullptr);

  /// Planar mode (config.planar.enabled): the floor frame is ground_T_world * world_T_camera * camera_T_base
  /// for the base, whose z, roll and pitch are held at 0. ground_T_world places the estimator's world frame
  /// (the first camera frame) in the floor frame; base_T_camera is the camera mount. A clean start has
  /// ground_T_world = base_T_camera (the base starts at the floor frame's origin). Default: both
  /// planarMountFromParams(config.planar).
  void setPlanarFrames(const Eigen::Isometry3d& ground_T_world, const Eigen::Isometry3d& base_T_camera);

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

  // The pose the planar constraint allows closest to `world_T_camera` (unchanged when planar mode is off).
  Eigen::Isometry3d constrain(const Eigen::Isometry3d& world_T_camera) const;

  VoConfig config_;
  Eigen::Isometry3d ground_T_world_, camera_T_base_;  // planar mode's floor frame and inverse mount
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
