#pragma once
// Pinhole camera with Brown-Conrady distortion (k1 k2 p1 p2 k3), as Kinect v1 datasets give it.

#include <array>
#include <string>

#include <Eigen/Core>

namespace kinect_vo {

/// Intrinsics of the colour camera that depth is registered to.
struct CameraModel {
  int width = 640;   ///< image width [px]
  int height = 480;  ///< image height [px]
  double fx = 0.0;   ///< focal length x [px]
  double fy = 0.0;   ///< focal length y [px]
  double cx = 0.0;   ///< principal point x [px]
  double cy = 0.0;   ///< principal point y [px]
  /// Distortion k1 k2 p1 p2 k3 [-]; all zero for a rectified image.
  std::array<double, 5> distortion{{0, 0, 0, 0, 0}};

  /// The largest image side accepted [px] (far beyond any RGB-D camera; keeps every pixel count an int).
  static constexpr int kMaxSide = 16384;

  /// Empty when usable; otherwise why not (bad size, zero, non-finite or absurd focal length, principal
  /// point far outside the image, non-finite or absurd distortion).
  std::string validate() const;

  bool hasDistortion() const;

  /// Back-projects pixel (u, v) [px] at depth z [m] to a point in the optical frame [m]
  /// (x right, y down, z forward), ignoring distortion.
  Eigen::Vector3f backProject(float u, float v, float z) const {
    return {static_cast<float>((u - cx) / fx) * z, static_cast<float>((v - cy) / fy) * z, z};
  }

  /// Removes lens distortion from a pixel [px] (iterative inverse of the Brown-Conrady model);
  /// returns the pixel an ideal pinhole camera would have seen.
  Eigen::Vector2d undistortPixel(double u, double v) const;
};

}  // namespace kinect_vo
