#include "kinect_vo/camera_model.h"

#include <algorithm>
#include <cmath>

namespace kinect_vo {

std::string CameraModel::validate() const {
  if (width <= 0 || height <= 0) return "camera size must be positive";
  if (width > kMaxSide || height > kMaxSide)
    return "camera size " + std::to_string(width) + "x" + std::to_string(height) + " exceeds " +
           std::to_string(kMaxSide) + " px per side";
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0.0 || fy <= 0.0)
    return "camera focal length must be positive and finite (got fx=" + std::to_string(fx) +
           ", fy=" + std::to_string(fy) + ")";
  // Bounds far outside any real lens (a Kinect has ~525 px at 640 px width), so only garbage is refused:
  // below 1 px or beyond 100 image sides the back-projection is numerically meaningless.
  const double side = std::max(width, height);
  if (fx < 1.0 || fy < 1.0 || fx > 100.0 * side || fy > 100.0 * side)
    return "camera focal length is absurd for a " + std::to_string(width) + "x" + std::to_string(height) +
           " image (fx=" + std::to_string(fx) + ", fy=" + std::to_string(fy) + "; expected 1 .. " +
           std::to_string(static_cast<int>(100.0 * side)) + " px)";
  if (!std::isfinite(cx) || !std::isfinite(cy)) return "camera principal point is not finite";
  if (cx < -width || cx > 2.0 * width || cy < -height || cy > 2.0 * height)
    return "camera principal point (" + std::to_string(cx) + ", " + std::to_string(cy) + ") lies far outside the image";
  for (double d : distortion)
    if (!std::isfinite(d) || std::fabs(d) > 1000.0) return "camera distortion is not finite or absurd (|d| > 1000)";
  return {};
}

bool CameraModel::hasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d CameraModel::undistortPixel(double u, double v) const {
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3], k3 = distortion[4];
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
