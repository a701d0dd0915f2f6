#pragma once
// Depth crop mask: features are detected only where depth can place them in 3D.

#include <opencv2/core.hpp>

namespace kinect_vo {

struct DepthMaskParams {
  double min_depth = 0.3;  ///< nearest usable depth [m] (Kinect v1 returns nothing below ~0.5 m)
  double max_depth = 6.0;  ///< farthest usable depth [m] (noise ~40 mm at 5 m, unreliable past 6 m)
  /// Erosion radius [px]: keeps keypoints off depth edges, where depth jumps between surfaces.
  int erode_radius = 2;
};

/// Builds a CV_8UC1 mask (255 = usable) from depth in metres (CV_32FC1, 0 invalid) into `mask`.
/// Returns the fraction of usable pixels [0..1].
double buildDepthMask(const cv::Mat& depth_m, const DepthMaskParams& params, cv::Mat& mask);

}  // namespace kinect_vo
