#pragma once
// Synthetic clouds for the core tests: points are made in the map frame (z up) and handed to
// the map in the camera's optical frame, as a depth camera would deliver them.

#include <Eigen/Geometry>

#include <cmath>
#include <vector>

namespace octomap_sink::test {
/// Pose of an optical frame (z forward, x right, y down) at `position` [m] looking along the
/// map's +x axis turned by `yaw` [rad] about z.
inline Eigen::Isometry3d opticalPose(const Eigen::Vector3d& position, double yaw = 0.0) {
  Eigen::Matrix3d optical_to_body;  // columns: optical x, y, z in a z-up body frame
  optical_to_body << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical_to_body;
  pose.translation() = position;
  return pose;
}

/// Packed x, y, z floats [m] in the sensor frame.
using Cloud = std::vector<float>;

inline void addWorldPoint(Cloud& cloud, const Eigen::Isometry3d& world_T_sensor, const Eigen::Vector3d& p) {
  const Eigen::Vector3d s = world_T_sensor.inverse() * p;
  cloud.push_back(float(s.x()));
  cloud.push_back(float(s.y()));
  cloud.push_back(float(s.z()));
}

/// Points on the plane x = `x` [m] for y in [y0, y1], z in [z0, z1], every `step` [m].
inline void addWallX(Cloud& cloud, const Eigen::Isometry3d& pose, double x, double y0, double y1, double z0, double z1,
                     double step) {
  for (double y = y0; y <= y1 + 1e-9; y += step)
    for (double z = z0; z <= z1 + 1e-9; z += step) addWorldPoint(cloud, pose, {x, y, z});
}

/// Points on the plane z = `z` [m] for x in [x0, x1], y in [y0, y1], every `step` [m].
inline void addPlaneZ(Cloud& cloud, const Eigen::Isometry3d& pose, double z, double x0, double x1, double y0, double y1,
                      double step) {
  for (double x = x0; x <= x1 + 1e-9; x += step)
    for (double y = y0; y <= y1 + 1e-9; y += step) addWorldPoint(cloud, pose, {x, y, z});
}

inline std::size_t pointCount(const Cloud& cloud) { return cloud.size() / 3; }

}  // namespace octomap_sink::test
