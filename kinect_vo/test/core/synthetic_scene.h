#pragma once
// A small ray-cast scene for tests with known answers: a textured back wall and floor seen by a Kinect-like
// camera. Texture is a fixed pseudo-random block pattern, so ORB finds stable corners.

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kinect_vo/rgbd_frame.h"

namespace kinect_vo {
namespace testing {

inline CameraModel kinectCamera() {
  CameraModel c;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

class SyntheticScene {
 public:
  SyntheticScene() {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> grey(0, 255);
    texture_.create(512, 512);
    // Blocks of 8x8 texels in random grey levels: strong corners at many scales.
    for (int r = 0; r < texture_.rows; r += 8)
      for (int c = 0; c < texture_.cols; c += 8) texture_(cv::Rect(c, r, 8, 8)).setTo(grey(rng));
    cv::GaussianBlur(texture_, texture_, cv::Size(3, 3), 0.8);
  }

  /// Renders the scene from `world_T_camera` (optical frame, world = the first camera at the origin).
  /// Wall: z = 2.5 m; floor: y = 0.8 m (y points down). depth_noise [m] is the std of Gaussian noise added to
  /// depth; pixel_noise [grey levels] to colour.
  RgbdFrame render(const Eigen::Isometry3d& world_T_camera, double stamp, double depth_noise = 0.0,
                   double pixel_noise = 0.0, unsigned seed = 1) const {
    const CameraModel cam = kinectCamera();
    RgbdFrame frame;
    frame.stamp = stamp;
    frame.camera = cam;
    frame.bgr.create(cam.height, cam.width, CV_8UC3);
    frame.depth.create(cam.height, cam.width, CV_32FC1);
    std::mt19937 rng(seed);
    std::normal_distribution<double> dn(0.0, depth_noise > 0 ? depth_noise : 1.0);
    std::normal_distribution<double> pn(0.0, pixel_noise > 0 ? pixel_noise : 1.0);
    const Eigen::Matrix3d r = world_T_camera.linear();
    const Eigen::Vector3d o = world_T_camera.translation();
    for (int v = 0; v < cam.height; ++v) {
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d ray_cam((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const Eigen::Vector3d ray = r * ray_cam;
        double t_hit = 1e9;
        double tu = 0, tv = 0;
        if (ray.z() > 1e-6) {  // wall
          const double t = (kWallZ - o.z()) / ray.z();
          if (t > 0 && t < t_hit) {
            const Eigen::Vector3d p = o + t * ray;
            t_hit = t;
            tu = p.x();
            tv = p.y();
          }
        }
        if (ray.y() > 1e-6) {  // floor
          const double t = (kFloorY - o.y()) / ray.y();
          if (t > 0 && t < t_hit) {
            const Eigen::Vector3d p = o + t * ray;
            t_hit = t;
            tu = p.x() + 7.0;  // another part of the texture than the wall
            tv = p.z();
          }
        }
        float depth = 0.0f;
        uint8_t value = 0;
        if (t_hit < 1e8) {
          depth = static_cast<float>(t_hit);  // ray_cam.z == 1, so t is the depth along the optical axis
          if (depth_noise > 0) depth += static_cast<float>(dn(rng));
          value = sample(tu, tv);
          if (pixel_noise > 0) value = cv::saturate_cast<uint8_t>(value + pn(rng));
        }
        frame.depth.at<float>(v, u) = depth;
        frame.bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(value, value, value);
      }
    }
    return frame;
  }

 private:
  static constexpr double kWallZ = 2.5;
  static constexpr double kFloorY = 0.8;
  static constexpr double kTexelsPerMetre = 160.0;

  uint8_t sample(double x, double y) const {
    const int c = static_cast<int>(std::floor(x * kTexelsPerMetre)) & (texture_.cols - 1);
    const int r = static_cast<int>(std::floor(y * kTexelsPerMetre)) & (texture_.rows - 1);
    return texture_(r, c);
  }

  cv::Mat1b texture_;
};

/// One scene shared by the tests of a binary: rendering it takes a while.
inline const SyntheticScene& sharedScene() {
  static const SyntheticScene scene;
  return scene;
}

/// `count` frames of the shared scene along a slow forward-right motion (15 mm and 5 mm per frame, 30 Hz, mild
/// depth noise), for the pipeline tests that compare paths frame by frame.
inline std::vector<RgbdFrame> slowMotionFrames(int count) {
  std::vector<RgbdFrame> out;
  for (int i = 0; i < count; ++i) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.015 * i, 0.0, 0.005 * i);
    out.push_back(sharedScene().render(pose, i / 30.0, 0.002, 2.0, 50 + i));
  }
  return out;
}

}  // namespace testing
}  // namespace kinect_vo
