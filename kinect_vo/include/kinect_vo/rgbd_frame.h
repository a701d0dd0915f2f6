#pragma once
// One RGB-D frame in the core's internal representation, and the conversions into it.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/camera_model.h"

namespace kinect_vo {

/// A colour image with a depth image registered to it.
/// Depth is always CV_32FC1 in metres with 0 meaning "no measurement", whatever the source encoding.
struct RgbdFrame {
  double stamp = 0.0;  ///< acquisition time [s]
  cv::Mat bgr;         ///< colour, CV_8UC3, BGR order
  cv::Mat depth;       ///< depth, CV_32FC1 [m], 0 = invalid
  CameraModel camera;  ///< intrinsics of the colour camera
};

/// How a raw depth image encodes distance.
struct DepthEncoding {
  /// Raw value per metre for integer images [1/m]: 1000 for millimetres, 5000 for TUM PNGs.
  /// Ignored for CV_32FC1, which is already metres.
  double depth_scale = 1000.0;
  /// Raw integer values that mean "no measurement" (Kinect: 0; some recorders also 65535).
  std::vector<int> invalid_values{0};
};

/// Converts a raw depth image (CV_16UC1 with `encoding.depth_scale`, or CV_32FC1 metres with NaN/Inf/<=0
/// invalid, as REP-118 allows) into metres with 0 for invalid, writing into `depth_m` (reallocated only
/// when its size or type differs, so a caller can reuse the buffer).
/// Returns an empty string on success, else the reason (e.g. an 8-bit or multi-channel image); on error
/// `depth_m` is left empty.
std::string convertDepthToMetres(const cv::Mat& raw, const DepthEncoding& encoding, cv::Mat& depth_m);

/// Empty when the frame can be processed, otherwise a human-readable reason: missing images, wrong
/// types, colour/depth size mismatch, size different from the camera model, unusable intrinsics.
std::string validateFrame(const RgbdFrame& frame);

}  // namespace kinect_vo
