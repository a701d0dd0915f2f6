#include "kinect_vo/pose_estimator.h"

#include "kinect_vo/static_gate.h"
#include "stopwatch.h"

namespace kinect_vo {

PoseEstimator::PoseEstimator(const VoConfig& config) : config_(config), ransac_(config.ransac) {}

void PoseEstimator::reset() {
  map_.clear();
  pose_ = Eigen::Isometry3d::Identity();
  lost_ = false;
}

FrameResult PoseEstimator::estimate(const FrameFeatures& frame) {
  Stopwatch watch;
  FrameResult result;
  result.stage_ms = frame.stage_ms;
  result.mask_fraction = frame.mask_fraction;
  result.clahe_applied = frame.clahe_applied;
  result.features = static_cast<int>(frame.features.size());
  auto finish = [&](TrackingState state, std::string reason) {
    result.state = state;
    result.reason = std::move(reason);
    result.world_T_camera = pose_;
    return result;
  };
  if (!frame.problem.empty()) {
    if (frame.rejected) return finish(TrackingState::kRejected, frame.problem);
    lost_ = initialised();
    return finish(TrackingState::kLost, frame.problem);
  }

  const FeatureSet& features = frame.features;
  const int needed = config_.ransac.min_correspondences;
  if (!initialised()) {
    if (result.features < needed)
      return finish(TrackingState::kLost, "only " + std::to_string(result.features) + " features with depth");
    matched_landmark_.assign(features.size(), -1);
    map_.addPose(frame.stamp, pose_, features.points, features.descriptors, matched_landmark_);
    result.stage_ms[kStageIntegrate] = watch.lap();
    return finish(TrackingState::kTracking, "");
  }

  watch.lap();
  map_.extractLocalModel(config_.local_model, model_);
  result.model_size = static_cast<int>(model_.size());
  result.stage_ms[kStageLocalModel] = watch.lap();

  matchDescriptors(features.descriptors, model_.descriptors, config_.effectiveMaxDistance(), matches_);
  src_.clear();
  dst_.clear();
  for (const DescriptorMatch& m : matches_) {
    src_.push_back(features.points[m.query]);
    dst_.push_back(model_.points[m.train]);
  }
  result.matches = static_cast<int>(matches_.size());
  result.stage_ms[kStageMatch] = watch.lap();

  const RansacResult fit = ransac_.estimate(src_, dst_);
  result.iterations = fit.iterations;
  result.inliers = static_cast<int>(fit.inliers.size());
  result.stage_ms[kStageRansac] = watch.lap();
  if (!fit.valid || !fit.transform.matrix().allFinite()) {
    lost_ = true;
    if (result.matches < needed)
      return finish(TrackingState::kLost, "only " + std::to_string(result.matches) + " matches");
    return finish(TrackingState::kLost, "no consistent motion among " + std::to_string(result.matches) + " matches");
  }

  const bool recovering = lost_;
  lost_ = false;
  if (!recovering && isStatic(pose_, fit.transform, config_.gate)) return finish(TrackingState::kStatic, "");

  pose_ = fit.transform;
  matched_landmark_.assign(features.size(), -1);
  for (int k : fit.inliers) matched_landmark_[matches_[k].query] = model_.landmark_ids[matches_[k].train];
  map_.addPose(frame.stamp, pose_, features.points, features.descriptors, matched_landmark_);
  result.stage_ms[kStageIntegrate] = watch.lap();
  return finish(recovering ? TrackingState::kRecovered : TrackingState::kTracking, "");
}

}  // namespace kinect_vo
