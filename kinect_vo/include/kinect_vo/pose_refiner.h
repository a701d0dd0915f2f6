#pragma once
// Refines a RANSAC pose on all its inliers by Gauss-Newton on reprojection and depth residuals, each scaled by
// the Kinect's measurement noise. RANSAC's 3D-3D fit treats a depth error (which grows with distance
// squared) like a lateral one; the image position of a feature is far more precise than its depth, so the
// rotation in particular comes out sharper.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "kinect_vo/camera_model.h"

namespace kinect_vo {

struct RefineParams {
  bool enabled = false;
  int iterations = 8;                  ///< Gauss-Newton steps at most [-]
  double pixel_sigma = 1.0;            ///< keypoint position noise at pyramid level 0 [px]
  /// Depth noise sigma(z) = depth_sigma_at_1m * z^2 (structured light: error grows with distance squared)
  double depth_sigma_at_1m = 0.0030;   ///< [m]
  double huber = 2.0;                  ///< residuals beyond this many sigmas count linearly [-]
  /// After refinement, a correspondence stays an inlier if its normalised residual norm is below this [-].
  double inlier_sigmas = 4.0;
};

/// One correspondence: a world point and what the current camera measured of it.
struct PointObservation {
  Eigen::Vector3d world;   ///< landmark position in the world frame [m]
  Eigen::Vector2d pixel;   ///< keypoint position [px] (same model as the back-projection)
  double depth = 0.0;      ///< measured depth [m]
  double pixel_sigma = 1.0;///< [px], grows with the keypoint's pyramid level
};

struct RefineResult {
  bool converged = false;
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double initial_cost = 0.0;   ///< robust cost before [-]
  double final_cost = 0.0;     ///< robust cost after [-]
  std::vector<int> inliers;    ///< observations within inlier_sigmas after refinement
};

/// Refines `world_T_camera` so the observations agree best; never returns a non-finite pose (falls back to the
/// initial one when a step fails).
RefineResult refinePose(const std::vector<PointObservation>& observations, const CameraModel& camera,
                        const Eigen::Isometry3d& world_T_camera, const RefineParams& params);

/// Indices of the observations whose normalised residual under `world_T_camera` is below params.inlier_sigmas.
std::vector<int> selectInliers(const std::vector<PointObservation>& observations, const CameraModel& camera,
                               const Eigen::Isometry3d& world_T_camera, const RefineParams& params);

}  // namespace kinect_vo
