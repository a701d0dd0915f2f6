// Writes the thesis's recording format: a TUM-style RGB-D directory (rgb/ and depth/ PNGs,
// rgb.txt, depth.txt, associations.txt), dataset.yaml with the camera, and odometry.txt with the
// base pose per frame. ROS-free (OpenCV only).
#pragma once

#include <array>
#include <fstream>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace kobuki_bridge
{
struct CameraIntrinsics
{
  int width = 0, height = 0;                 ///< [px]
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  ///< [px]
  std::array<double, 5> distortion{};        ///< plumb bob k1 k2 p1 p2 k3 [-]
};

/// Base pose that goes with a frame: position [m], heading [rad].
struct BasePose
{
  double x = 0.0, y = 0.0, theta = 0.0;
};

class TumWriter
{
public:
  ~TumWriter();

  /// Creates directory (and rgb/, depth/) and the index files. Refuses a directory that already
  /// holds a dataset.yaml (no silent overwrite). false with error on failure.
  bool open(const std::string& directory, const std::string& name, std::string& error);
  bool isOpen() const { return open_; }

  /// Camera description for dataset.yaml. depth_registered_to_rgb: depth pixels align with RGB.
  void setCamera(const CameraIntrinsics& intrinsics, bool depth_registered_to_rgb);

  /// Writes one frame. rgb: CV_8UC3 in RGB order [width x height]; depth: CV_16UC1 [mm] or
  /// CV_32FC1 [m] (converted to mm; NaN, inf, <= 0 and > 65.535 m become 0 = invalid); times
  /// [s]; pose of the base at t_rgb. Images are copied to disk, not kept. false with error.
  bool addFrame(double t_rgb, const cv::Mat& rgb, double t_depth, const cv::Mat& depth, const BasePose& pose,
                std::string& error);

  /// Rewrites dataset.yaml with the current frame count (also done after every frame, so a
  /// killed recorder still leaves a readable dataset) and closes the index files.
  void close();

  int frames() const { return frames_; }
  const std::string& directory() const { return directory_; }

  /// Depth PNG units per metre (16-bit millimetres) [1/m].
  static constexpr double kDepthScale = 1000.0;

private:
  bool writeYaml(std::string& error) const;

  bool open_ = false;
  std::string directory_, name_;
  std::optional<CameraIntrinsics> camera_;
  bool registered_ = true;
  int frames_ = 0;
  std::ofstream rgb_txt_, depth_txt_, associations_txt_, odometry_txt_;
};
}  // namespace kobuki_bridge
