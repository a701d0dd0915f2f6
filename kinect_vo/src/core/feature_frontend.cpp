#include "kinect_vo/feature_frontend.h"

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

}  // namespace kinect_vo
