#include "kinect_vo/static_gate.h"

#include <algorithm>
#include <cmath>

namespace kinect_vo {

double rotationAngle(const Eigen::Isometry3d& transform) {
  const double c = (transform.linear().trace() - 1.0) / 2.0;
  return std::acos(std::max(-1.0, std::min(1.0, c)));
}

bool isStatic(const Eigen::Isometry3d& held, const Eigen::Isometry3d& measured, const StaticGateParams& params) {
  if (!params.enabled) return false;
  const Eigen::Isometry3d delta = held.inverse() * measured;
  return delta.translation().norm() < params.translation && rotationAngle(delta) < params.rotation_deg * M_PI / 180.0;
}

}  // namespace kinect_vo
