#pragma once
// Registering depth to colour for sequences whose depth was recorded in the infrared camera's image
// (dataset.yaml: depth_registered_to_rgb: false) and that come without the colour camera's calibration.
//
// The Kinect's two cameras sit side by side with nearly parallel axes; what separates their images is
// mostly a zoom (different focal lengths) and a shift (baseline parallax at the scene's typical depth, and
// principal point offsets). That affine mapping is estimated from the data itself: depth discontinuities
// (object outlines) must land on colour edges.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace kinect_vo {

/// colour pixel = centre + (depth pixel - centre) / scale + shift.
struct DepthToColourMapping {
  double scale = 1.0;     ///< depth focal length / colour focal length [-]
  double shift_u = 0.0;   ///< [px] in the colour image
  double shift_v = 0.0;   ///< [px] in the colour image
  double centre_u = 0.0;  ///< zoom centre, the depth camera's principal point [px]
  double centre_v = 0.0;  ///< [px]
};

/// One frame for the estimation: colour (CV_8UC3 or CV_8UC1) and depth (CV_32FC1 [m], 0 invalid), same size.
struct RegistrationSample {
  cv::Mat colour;
  cv::Mat depth_m;
};

struct RegistrationEstimate {
  DepthToColourMapping mapping;
  double edge_distance = 0.0;           ///< mean distance of depth edges to colour edges after mapping [px]
  double edge_distance_identity = 0.0;  ///< the same without mapping [px]
  int edge_points = 0;                  ///< depth-edge pixels used [-]
};

/// Searches the scale (0.85-1.30) and shift (+-24 px) that bring depth discontinuities closest to colour
/// edges over all samples (coarse grid, then a finer one around the best). Returns an empty string on
/// success; an error when the samples have too few depth edges to decide, or when the best mapping is not
/// clearly better than none (then the caller should treat the depth as registered).
std::string estimateDepthToColour(const std::vector<RegistrationSample>& samples, double centre_u, double centre_v,
                                  RegistrationEstimate& estimate);

/// Resamples depth images onto the colour image grid with a fixed mapping (the lookup maps are built once).
class DepthRegistrar {
 public:
  /// Prepares the lookup for images of `size` [px].
  void configure(const DepthToColourMapping& mapping, cv::Size size);
  bool configured() const { return !map_u_.empty(); }
  const DepthToColourMapping& mapping() const { return mapping_; }
  cv::Size mapping_size() const { return map_u_.size(); }

  /// `depth_m` CV_32FC1 [m] (0 invalid) of the configured size -> `registered`, same size; pixels that map
  /// outside the depth image are 0. Nearest neighbour: interpolating across a depth edge would invent surfaces.
  void apply(const cv::Mat& depth_m, cv::Mat& registered) const;

 private:
  DepthToColourMapping mapping_;
  cv::Mat map_u_, map_v_;
};

}  // namespace kinect_vo
