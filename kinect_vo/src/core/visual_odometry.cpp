#include "kinect_vo/visual_odometry.h"

#include <chrono>

#include "kinect_vo/depth_mask.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/point_cloud.h"
#include "kinect_vo/static_gate.h"

namespace kinect_vo {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

const char* toString(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking: return "TRACKING";
    case TrackingState::kStatic: return "STATIC";
    case TrackingState::kLost: return "LOST";
    case TrackingState::kRecovered: return "RECOVERED";
    case TrackingState::kRejected: return "REJECTED";
  }
  return "UNKNOWN";
}

const char* stageName(int stage) {
  static const char* const kNames[kStageCount] = {"mask", "clahe", "cloud", "features", "local_model",
                                                   "match", "ransac", "integrate"};
  return stage >= 0 && stage < kStageCount ? kNames[stage] : "unknown";
}

VisualOdometry::VisualOdometry(const VoConfig& config)
    : config_(config), contrast_(config.contrast), extractor_(config.features), ransac_(config.ransac) {}

void VisualOdometry::reset() {
  map_.clear();
  pose_ = Eigen::Isometry3d::Identity();
  lost_ = false;
}

FrameResult VisualOdometry::process(const RgbdFrame& frame) {
  const Clock::time_point start = Clock::now();
  FrameResult result;
  result.world_T_camera = pose_;
  auto finish = [&](TrackingState state, std::string reason) {
    result.state = state;
    result.reason = std::move(reason);
    result.world_T_camera = pose_;
    result.total_ms = msSince(start);
    return result;
  };

  std::string error = validateFrame(frame);
  if (!error.empty()) return finish(TrackingState::kRejected, error);

  Clock::time_point t = Clock::now();
  result.mask_fraction = buildDepthMask(frame.depth, config_.mask, mask_);
  result.stage_ms[kStageMask] = msSince(t);
  if (result.mask_fraction <= 0.0) {
    lost_ = initialised();
    return finish(TrackingState::kLost, "no valid depth in range");
  }

  t = Clock::now();
  result.clahe_applied = contrast_.apply(frame.bgr, gray_);
  result.stage_ms[kStageContrast] = msSince(t);

  t = Clock::now();
  buildOrganisedCloud(frame.depth, frame.camera, cloud_);
  result.stage_ms[kStageCloud] = msSince(t);

  t = Clock::now();
  extractor_.extract(gray_, mask_, frame.depth, frame.camera, features_);
  contrast_.reportFeatureCount(features_.detected);
  result.features = static_cast<int>(features_.size());
  result.stage_ms[kStageFeatures] = msSince(t);

  const int needed = config_.ransac.min_correspondences;
  if (!initialised()) {
    if (result.features < needed)
      return finish(TrackingState::kLost, "only " + std::to_string(result.features) + " features with depth");
    t = Clock::now();
    matched_landmark_.assign(features_.size(), -1);
    map_.addPose(frame.stamp, pose_, features_.points, features_.descriptors, matched_landmark_);
    result.stage_ms[kStageIntegrate] = msSince(t);
    return finish(TrackingState::kTracking, "");
  }

  t = Clock::now();
  map_.extractLocalModel(config_.local_model, model_);
  result.model_size = static_cast<int>(model_.size());
  result.stage_ms[kStageLocalModel] = msSince(t);

  t = Clock::now();
  matchDescriptors(features_.descriptors, model_.descriptors, config_.effectiveMaxDistance(), matches_);
  src_.clear();
  dst_.clear();
  for (const DescriptorMatch& m : matches_) {
    src_.push_back(features_.points[m.query]);
    dst_.push_back(model_.points[m.train]);
  }
  result.matches = static_cast<int>(matches_.size());
  result.stage_ms[kStageMatch] = msSince(t);

  t = Clock::now();
  const RansacResult estimate = ransac_.estimate(src_, dst_);
  result.iterations = estimate.iterations;
  result.inliers = static_cast<int>(estimate.inliers.size());
  result.stage_ms[kStageRansac] = msSince(t);
  if (!estimate.valid || !estimate.transform.matrix().allFinite()) {
    lost_ = true;
    if (result.matches < needed)
      return finish(TrackingState::kLost, "only " + std::to_string(result.matches) + " matches");
    return finish(TrackingState::kLost, "no consistent motion among " + std::to_string(result.matches) + " matches");
  }

  const bool recovering = lost_;
  lost_ = false;
  if (!recovering && isStatic(pose_, estimate.transform, config_.gate))
    return finish(TrackingState::kStatic, "");

  t = Clock::now();
  pose_ = estimate.transform;
  matched_landmark_.assign(features_.size(), -1);
  for (int k : estimate.inliers) matched_landmark_[matches_[k].query] = model_.landmark_ids[matches_[k].train];
  map_.addPose(frame.stamp, pose_, features_.points, features_.descriptors, matched_landmark_);
  result.stage_ms[kStageIntegrate] = msSince(t);
  return finish(recovering ? TrackingState::kRecovered : TrackingState::kTracking, "");
}

}  // namespace kinect_vo
