#pragma once
// Loop closure for the back-end: which earlier keyframes may see the place a new keyframe sees (by appearance,
// through the bag-of-words LoopIndex, and by pose, the keyframes near the new one's corrected pose), and the
// geometric verification of one candidate (descriptor matching, RigidRansac on the 3D-3D correspondences,
// refinement on reprojection and depth): a relative pose with its information matrix, or why not. No ROS;
// not thread-safe (the back-end's worker thread owns it).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "kinect_vo/camera_model.h"
#include "kinect_vo/features.h"
#include "kinect_vo/pose_graph.h"

namespace kinect_vo {

/// What verification needs of one keyframe: its features (camera optical frame) and where the graph has it.
struct LoopKeyframe {
  std::int64_t id = 0;
  double stamp = 0.0;  ///< [s]
  CameraModel camera;
  FeatureSet features;  ///< keypoints, descriptors and 3D points [m] (the VO's features of that frame)
  /// The keyframe's pose in the graph's frame (corrected when the graph has been optimised) [m].
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();
};

struct LoopVerifyParams {
  int max_distance = 50;         ///< [bits] Hamming distance a match may have at most
  double ratio = 0.8;            ///< [-] best / second-best distance ratio a match must beat (0: off)
  double inlier_threshold = 0.05;  ///< [m] RANSAC 3D inlier distance
  int ransac_iterations = 500;   ///< [-] hypotheses at most
  int min_inliers = 40;          ///< [-] inliers after refinement a loop needs
  double min_inlier_ratio = 0.3;  ///< [-] inliers / matches a loop needs
  int seed = 7;                  ///< [-] RANSAC seed (runs are reproducible)
};

struct LoopVerification {
  bool accepted = false;
  std::string reason;  ///< why not, when not accepted
  int matches = 0, inliers = 0;
  /// candidate_T_query: the query keyframe's camera in the candidate keyframe's camera frame [m].
  Eigen::Isometry3d candidate_T_query = Eigen::Isometry3d::Identity();
  /// Information of candidate_T_query in PoseGraphEdge's residual order (translation, rotation).
  Information6 information = Information6::Identity();
  double time_ms = 0.0;
};

/// Verifies that `query` and `candidate` see the same place and measures their relative pose. Never throws.
LoopVerification verifyLoop(const LoopKeyframe& query, const LoopKeyframe& candidate, const LoopVerifyParams& params);

}  // namespace kinect_vo
