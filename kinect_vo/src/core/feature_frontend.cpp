#include "kinect_vo/feature_frontend.h"

#include <opencv2/imgproc.hpp>

#include "kinect_vo/depth_mask.h"
#include "kinect_vo/point_cloud.h"
#include "stopwatch.h"

namespace kinect_vo {

FeatureFrontend::FeatureFrontend(const VoConfig& config)
    : config_(config), contrast_(config.contrast), extractor_(config.features) {}

void FeatureFrontend::process(const RgbdFrame& frame, FrameFeatures& out) {
  out.stamp = frame.stamp;
  out.camera = frame.camera;
  out.features.keypoints.clear();
  out.features.points.clear();
  out.features.descriptors.release();
  out.features.detected = 0;
  out.stage_ms.fill(0.0);
  out.mask_fraction = 0.0;
  out.clahe_applied = false;
  out.problem.clear();
  out.rejected = false;

  out.problem = validateFrame(frame);
  if (!out.problem.empty()) {
    out.rejected = true;
    out.cloud.release();
    return;
  }
  Stopwatch watch;
  out.mask_fraction = buildDepthMask(frame.depth, config_.mask, mask_);
  out.stage_ms[kStageMask] = watch.lap();
  if (out.mask_fraction <= 0.0) {
    out.problem = "no valid depth in range";
    out.cloud.release();
    return;
  }
  out.clahe_applied = contrast_.apply(frame.bgr, gray_);
  out.stage_ms[kStageContrast] = watch.lap();
  buildOrganisedCloud(frame.depth, frame.camera, out.cloud);
  out.stage_ms[kStageCloud] = watch.lap();
  extractor_.extract(gray_, mask_, frame.depth, frame.camera, out.features);
  contrast_.reportFeatureCount(out.features.detected);
  out.stage_ms[kStageFeatures] = watch.lap();
}

void FeatureFrontend::warmUp() {
  try {
    RgbdFrame frame;
    frame.camera.fx = frame.camera.fy = 525.0;
    frame.camera.cx = 319.5;
    frame.camera.cy = 239.5;
    cv::Mat grey(frame.camera.height, frame.camera.width, CV_8UC1);
    cv::RNG(1).fill(grey, cv::RNG::UNIFORM, 0, 256);
    cv::cvtColor(grey, frame.bgr, cv::COLOR_GRAY2BGR);
    frame.depth = cv::Mat(grey.size(), CV_32FC1, cv::Scalar(1.5f));
    FrameFeatures ignored;
    process(frame, ignored);
    // The made-up frame must not steer CLAHE's auto mode: the first real frame starts as without a warm-up.
    contrast_.reportFeatureCount(-1);
  } catch (...) {
    // Only a warm-up: the real frames report their own failures.
  }
}

}  // namespace kinect_vo
