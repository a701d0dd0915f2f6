#pragma once
// Local bundle adjustment for the back-end: the newest keyframes' poses and the landmarks they observe,
// refined together with Ceres on the reprojection and depth residuals the VO's refinement uses (each scaled by
// the Kinect's noise, Huber loss), the oldest keyframe(s) of the window held fixed. No ROS.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/camera_model.h"

namespace kinect_vo {

struct BundleObservation {
  int keyframe = -1;                                ///< index into BundleProblem::world_T_keyframe
  int landmark = -1;                                ///< index into BundleProblem::landmarks
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  ///< [px], the plain pinhole model (as the refiner's)
  double depth = 0.0;                               ///< [m]
  double pixel_sigma = 1.0;                         ///< [px]
};

/// Optional: what the VO measured of the motion between two keyframes (all the frames between them, which the
/// keyframes' own landmarks do not hold), as a soft constraint beside the landmarks.
struct BundlePosePrior {
  int from = -1, to = -1;                                       ///< indices into world_T_keyframe
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();  ///< [m]
  double sigma_translation = 0.01;                              ///< [m] per axis
  double sigma_rotation = 0.01;                                 ///< [rad] per axis
};

struct BundleProblem {
  CameraModel camera;
  std::vector<Eigen::Isometry3d> world_T_keyframe;  ///< camera optical frames [m]; changed in place
  std::vector<bool> fixed;                          ///< per keyframe: held (the gauge); at least one
  std::vector<Eigen::Vector3d> landmarks;           ///< world positions [m]; changed in place
  std::vector<BundleObservation> observations;
  std::vector<BundlePosePrior> priors;  ///< may be empty (landmarks only)
};

struct BundleParams {
  double depth_sigma_at_1m = 0.003;  ///< [m] depth noise at 1 m, grows with z^2
  double huber = 2.0;                ///< [-] sigmas
  int max_iterations = 10;           ///< [-] Levenberg-Marquardt iterations
  int min_observations = 2;          ///< [-] landmarks seen by fewer keyframes are left out
};

struct BundleReport {
  bool usable = false;  ///< the poses and landmarks were updated
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  std::size_t landmarks_used = 0, observations_used = 0;
  double time_ms = 0.0;
  std::string message;
};

/// Adjusts `problem` in place. Never throws; leaves it unchanged when not usable.
BundleReport adjustBundle(BundleProblem& problem, const BundleParams& params = BundleParams());

}  // namespace kinect_vo
