#pragma once
// Static gating (METHOD.md 11.12): hold the pose while the measured motion is too small to be real, so a
// still camera does not drift and its frames do not pile up in the map.

#include <Eigen/Geometry>

namespace kinect_vo {

struct StaticGateParams {
  bool enabled = true;
  /// Motion relative to the last integrated pose below both limits keeps the held pose.
  double translation = 0.005;  ///< [m]
  double rotation_deg = 0.3;   ///< [deg]
};

/// True when the motion from `held` to `measured` is below both thresholds, i.e. the frame is static.
bool isStatic(const Eigen::Isometry3d& held, const Eigen::Isometry3d& measured, const StaticGateParams& params);

/// Rotation angle of a transform [rad].
double rotationAngle(const Eigen::Isometry3d& transform);

}  // namespace kinect_vo
