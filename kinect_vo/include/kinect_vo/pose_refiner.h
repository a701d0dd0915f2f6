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
  int iterations = 8;        ///< Gauss-Newton steps at most [-]
  double pixel_sigma = 1.0;  ///< keypoint position noise at pyramid level 0 [px]
  /// Depth noise sigma(z) = depth_sigma_at_1m * z^2 (structured light: error grows with distance squared)
  double depth_sigma_at_1m = 0.0030;  ///< [m]
  double huber = 2.0;                 ///< residuals beyond this many sigmas count linearly [-]
  /// After refinement, a correspondence stays an inlier if its normalised residual norm is below this [-].
  double inlier_sigmas = 4.0;
  /// Measure the noise instead of assuming it: after a first pass with the sigmas above, the pixel and the
  /// depth sigma are each multiplied by a robust scale of this frame's normalised residuals (1.4826 x median
  /// absolute value) and the pose is refined again. The fixed model's ratio of pixel to depth weight is right
  /// for one sensor and one quality of depth-to-colour registration only.
  bool estimate_scales = false;
  /// Each estimated factor stays within [1 / scale_bound, scale_bound] of the configured sigma [-].
  double scale_bound = 4.0;
  /// With estimate_scales: the matches that count as inliers after refinement are judged in the measured sigmas
  /// too (inlier_sigmas of them), not in the configured ones.
  bool scaled_inlier_gate = false;
};

/// Multipliers of the configured pixel and depth sigmas (1, 1: the fixed model).
struct NoiseScales {
  double pixel = 1.0;  ///< [-]
  double depth = 1.0;  ///< [-]
};

/// One correspondence: a world point and what the current camera measured of it.
struct PointObservation {
  Eigen::Vector3d world;     ///< landmark position in the world frame [m]
  Eigen::Vector2d pixel;     ///< keypoint position [px] (same model as the back-projection)
  double depth = 0.0;        ///< measured depth [m]
  double pixel_sigma = 1.0;  ///< [px], grows with the keypoint's pyramid level
};

struct RefineResult {
  bool converged = false;
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double initial_cost = 0.0;  ///< robust cost before [-]
  double final_cost = 0.0;    ///< robust cost after [-]
  std::vector<int> inliers;   ///< observations within inlier_sigmas after refinement (under `scales`)
  NoiseScales scales;         ///< what the final pass used (estimated, or 1, 1)
  /// Gauss-Newton Hessian J^T W J at the refined pose over the given observations (Huber weights, `scales`): the
  /// information of the twist xi (translation, then rotation [rad]) of the left perturbation
  /// camera_T_world <- exp(xi) * camera_T_world, i.e. a perturbation in the camera frame. Zero unless converged.
  /// poseInformationInWorld() re-expresses it for world_T_camera as a pose-graph edge world -> camera weighs it.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

/// Refines `world_T_camera` so the observations agree best; never returns a non-finite pose (falls back to the
/// initial one when a step fails).
RefineResult refinePose(const std::vector<PointObservation>& observations, const CameraModel& camera,
                        const Eigen::Isometry3d& world_T_camera, const RefineParams& params);

/// Indices of the observations whose normalised residual under `world_T_camera` is below params.inlier_sigmas.
std::vector<int> selectInliers(const std::vector<PointObservation>& observations, const CameraModel& camera,
                               const Eigen::Isometry3d& world_T_camera, const RefineParams& params,
                               const NoiseScales& scales = NoiseScales());

/// Robust scales (1.4826 x median absolute value) of the pixel and the depth residuals under `world_T_camera`,
/// times `scales` (the sigmas they multiply), each factor limited to [1 / params.scale_bound,
/// params.scale_bound]; `scales` unchanged with fewer than kMinObservationsForScales usable observations.
NoiseScales estimateNoiseScales(const std::vector<PointObservation>& observations, const CameraModel& camera,
                                const Eigen::Isometry3d& world_T_camera, const RefineParams& params,
                                const NoiseScales& scales = NoiseScales());

/// The Gauss-Newton Hessian J^T W J of the observations at `world_T_camera` (Huber weights, residuals in sigmas
/// under `scales`), in RefineResult::information's parametrisation. Observations behind the camera add nothing.
Eigen::Matrix<double, 6, 6> refineInformation(const std::vector<PointObservation>& observations,
                                              const CameraModel& camera, const Eigen::Isometry3d& world_T_camera,
                                              const RefineParams& params, const NoiseScales& scales = NoiseScales());

/// RefineResult::information (a left twist of camera_T_world) as the information of world_T_camera measured as a
/// relative pose world -> camera in PoseGraphEdge's residual order: the translation error in the world frame
/// (t - t_measured) and the rotation error on the right (R_measured^T R as a rotation vector). With
/// camera_T_world = exp(xi) * C0, world_T_camera = C0^-1 * exp(-xi): the translation moves by -R rho and the
/// rotation by -omega on the right, so e = J xi with J = -diag(R, I) (R = world_T_camera's rotation) and the
/// information becomes J^-T H J^-1 = diag(R, I) H diag(R^T, I). Symmetrised.
Eigen::Matrix<double, 6, 6> poseInformationInWorld(const Eigen::Matrix<double, 6, 6>& camera_twist_information,
                                                   const Eigen::Isometry3d& world_T_camera);

/// Below this many observations a median of residuals says more about the pose than about the noise.
constexpr int kMinObservationsForScales = 20;

}  // namespace kinect_vo
