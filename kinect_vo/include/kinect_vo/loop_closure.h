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
#include "kinect_vo/pose_refiner.h"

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
  /// Correspondences per RANSAC hypothesis [-]: fewer than the VO's 7 because a loop's matches hold far more
  /// outliers (an all-inlier base of 4 at 40 % inliers takes ~270 draws at 99.9 %, a base of 7 ~4,200).
  int ransac_base_size = 4;
  /// The inliers (in the candidate's frame) must spread at least this much [m] along their second principal axis
  /// (standard deviation): a patch or a line of matches pins the pose down poorly and is where look-alikes hide.
  double min_spread = 0.10;
  /// At least this fraction of the inliers must lie off their dominant plane (farther from it than 3 depth sigmas
  /// of the refiner's noise model, and 1 cm): matches on a single plane (a poster, a tiled floor, a repeated
  /// wall pattern) are confirmed by texture alone, the 3D check adds nothing to the appearance (0: off) [-].
  double min_off_plane_fraction = 0.1;
  int plane_hypotheses = 100;  ///< [-] 3-point plane hypotheses drawn to find the dominant plane
  /// Refinement on reprojection and depth (enabled is ignored: verification always refines). Its pixel sigma
  /// grows with the query keypoint's pyramid level by pyramid_scale per level.
  RefineParams refine = defaultRefineParams();
  double pyramid_scale = 1.2;  ///< [-] the detector's scale factor between pyramid levels (FeatureParams::orb_scale)
  /// The refiner's Hessian treats the candidate's points as exact; they are measured by the same sensor as the
  /// query's pixels and depths, so the residuals' real covariance is about twice the modelled one [-].
  double information_scale = 0.5;

  static RefineParams defaultRefineParams() {
    RefineParams p;
    p.enabled = true;
    p.iterations = 10;
    return p;
  }
};

struct LoopVerification {
  bool accepted = false;
  std::string reason;  ///< why not, when not accepted
  int matches = 0, inliers = 0;
  int ransac_inliers = 0;  ///< RANSAC's inliers before refinement [-]
  /// Standard deviations of the inliers (candidate frame) along their principal axes, largest first [m].
  Eigen::Vector3d inlier_extent = Eigen::Vector3d::Zero();
  double off_plane_fraction = 0.0;  ///< inliers off their dominant plane / inliers [-]
  /// candidate_T_query: the query keyframe's camera in the candidate keyframe's camera frame [m].
  Eigen::Isometry3d candidate_T_query = Eigen::Isometry3d::Identity();
  /// Information of candidate_T_query in PoseGraphEdge's residual order (translation, rotation): the refinement's
  /// Gauss-Newton Hessian on the final inliers (poseInformationInWorld, candidate = world) times
  /// information_scale. Identity unless accepted.
  Information6 information = Information6::Identity();
  double time_ms = 0.0;  ///< wall time of the verification [ms]
};

/// Verifies that `query` and `candidate` see the same place and measures their relative pose. Never throws.
LoopVerification verifyLoop(const LoopKeyframe& query, const LoopKeyframe& candidate, const LoopVerifyParams& params);

}  // namespace kinect_vo
