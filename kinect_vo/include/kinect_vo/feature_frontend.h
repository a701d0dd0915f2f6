#pragma once
// The front half of the visual odometry: depth mask, contrast enhancement, organised cloud, features.
// Runs without any state but its buffers and the CLAHE auto switch, so it can live in its own thread/nodelet.

#include <string>

#include <opencv2/core.hpp>

#include "kinect_vo/contrast.h"
#include "kinect_vo/features.h"
#include "kinect_vo/rgbd_frame.h"
#include "kinect_vo/tracking_types.h"
#include "kinect_vo/vo_config.h"

namespace kinect_vo {

/// What the front-end hands to the pose estimator for one frame.
struct FrameFeatures {
  double stamp = 0.0;  ///< [s]
  CameraModel camera;
  FeatureSet features;         ///< features with depth, camera optical frame [m]
  cv::Mat cloud;               ///< organised cloud, CV_32FC3 [m], NaN invalid (empty when unusable)
  double mask_fraction = 0.0;  ///< usable depth pixels [0..1]
  bool clahe_applied = false;
  StageTimes stage_ms{};  ///< front-end stages filled [ms]
  /// Empty when usable. Otherwise why not; `rejected` tells a bad input (REJECTED) from a scene without
  /// usable depth (LOST).
  std::string problem;
  bool rejected = false;
};

class FeatureFrontend {
 public:
  explicit FeatureFrontend(const VoConfig& config = VoConfig::defaults());

  /// Fills `out` for `frame` (its buffers are reused; `out.cloud` is written in place, so hand a fresh
  /// FrameFeatures to each consumer that keeps one). Never throws on bad input.
  void process(const RgbdFrame& frame, FrameFeatures& out);

  /// Runs one made-up 640x480 frame through process(). OpenCV's first CLAHE and ORB calls take ~0.2 s of
  /// one-time setup; every user of a front-end (a pipeline thread, a nodelet worker) spends it here, before
  /// the first real frame, which would otherwise push out the frames behind it. Never throws.
  void warmUp();

 private:
  VoConfig config_;
  ContrastEnhancer contrast_;
  FeatureExtractor extractor_;
  cv::Mat mask_, gray_;
};

}  // namespace kinect_vo
