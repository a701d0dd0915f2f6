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

// Defaults chosen with kinect_vo_loop_index_bench on every keyframe pair (every 5th frame, > 3 s apart) of
// tum_fr1_rpy_a and 7scenes_redkitchen_a and every pair across the two (perceptual aliasing): no accepted pair whose
// pose is more than 0.1 m / 5 deg off the ground truth, nothing accepted across the sequences, and the most
// ground-truth revisits (<= 0.5 m, <= 30 deg) accepted of the settings tried (the bench's gate sweep prints them).
struct LoopVerifyParams {
  /// [bits] Hamming distance a match may have at most (first and guided stage). Wider than the VO's 35: between
  /// views up to 30 deg and 0.5 m apart the same corner's descriptor changes more than between frames.
  int max_distance = 64;
  double ratio = 0.9;              ///< [-] best / second-best distance ratio a first-stage match must beat (0: off)
  double inlier_threshold = 0.05;  ///< [m] RANSAC 3D inlier distance
  int ransac_iterations = 500;     ///< [-] hypotheses at most
  int min_inliers = 25;            ///< [-] inliers after refinement a loop needs
  double min_inlier_ratio = 0.3;   ///< [-] inliers / matches (guided matches with the guided stage) a loop needs
  /// [m] A loop's measured translation may be at most this (0: no limit). Past ~0.5 m the few matches two views
  /// share measured poses 0.1-0.3 m and 2-7 deg off the ground truth on 7scenes_redkitchen_a, with a Hessian
  /// that claimed centimetres (chi^2 in the hundreds): a closer keyframe of the same place makes the better edge.
  double max_translation = 0.5;
  int seed = 7;  ///< [-] RANSAC seed (runs are reproducible)
  /// RANSAC's best hypothesis on the ratio-test matches needs this many inliers before the guided stage [-].
  int min_ransac_inliers = 12;
  /// Guided matching: with the first estimate, every candidate point is projected into the query image and each
  /// query feature takes the nearest descriptor (max_distance, no ratio test) among those landing within this
  /// radius [px]; the pose is refined again on these and the gates judge their inliers. The ratio test alone keeps
  /// too few matches across a viewpoint change to tell a loop from chance (0: no guided stage).
  double guided_radius = 20.0;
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
  /// Errors that more matches do not average away (depth-to-colour registration, intrinsics, rolling shutter,
  /// keypoints on depth edges): added to the covariance the Hessian gives, Sigma = (s H)^-1 + diag(t^2 I, r^2 I), so
  /// a loop with hundreds of inliers does not claim a millimetre. The whitened error against ground truth of the
  /// accepted loops on the development sequences (kinect_vo_loop_index_bench, 423 pairs) had a median chi^2 (6 dof,
  /// expected 5.3) of 582 without a floor, 55 with 1 cm / 0.005 rad, 18 with 2 cm / 0.01 rad and 8.8 (p90 12.4,
  /// below PoseGraphOptions::reject_chi2) with these defaults; ground truth's own error is in it (mocap timing,
  /// KinectFusion), so they lean to caution.
  double floor_translation_sigma = 0.03;  ///< [m] (0: none)
  double floor_rotation_sigma = 0.015;    ///< [rad] (0: none)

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
  int ransac_inliers = 0;  ///< RANSAC's inliers among the ratio-test matches [-]
  int guided_matches = 0;  ///< matches of the guided stage (0 without it); `inliers` are among these then [-]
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
