#include "kinect_vo/camera_model.h"

#include <cmath>

namespace kinect_vo {

std::string CameraModel::validate() const {
  if (width <= 0 || height <= 0) return "camera size must be positive";
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0.0 || fy <= 0.0)
    return "camera focal length must be positive and finite (got fx=" + std::to_string(fx) +
           ", fy=" + std::to_string(fy) + ")";
  if (!std::isfinite(cx) || !std::isfinite(cy)) return "camera principal point is not finite";
  for (double d : distortion)
    if (!std::isfinite(d)) return "camera distortion is not finite";
  return {};
}

bool CameraModel::hasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d CameraModel::undistortPixel(double u, double v) const {
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double xd = (u - cx) / fx, yd = (v - cy) / fy;
  double x = xd, y = yd;
  // Fixed-point iteration on the forward model; converges in a few steps for Kinect-sized distortion.
  for (int i = 0; i < 10; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    const double nx = (xd - dx) / radial, ny = (yd - dy) / radial;
    if (!std::isfinite(nx) || !std::isfinite(ny)) return {u, v};  // diverged: keep the raw pixel
    x = nx;
    y = ny;
  }
  return {x * fx + cx, y * fy + cy};
}

}  // namespace kinect_vo
