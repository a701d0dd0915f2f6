#include "kinect_vo/pose_estimator.h"

#include <cmath>
#include <limits>

#include "kinect_vo/static_gate.h"
#include "stopwatch.h"

namespace kinect_vo {

Eigen::Isometry3d planarMountFromParams(const PlanarParams& params) {
  Eigen::Matrix3d optical;  // columns: the optical axes x (right), y (down), z (forward) in the base frame
  optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  // A positive pitch about the base's y axis turns the forward axis towards the floor.
  mount.linear() = Eigen::AngleAxisd(params.camera_pitch_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) * optical;
  mount.translation() = Eigen::Vector3d(0.0, 0.0, params.camera_height);
  return mount;
}

Eigen::Isometry3d projectToFloor(const Eigen::Isometry3d& floor_T_base) {
  const Eigen::Matrix3d& r = floor_T_base.linear();
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.translation() = Eigen::Vector3d(floor_T_base.translation().x(), floor_T_base.translation().y(), 0.0);
  return out;
}

PoseEstimator::PoseEstimator(const VoConfig& config) : config_(config), ransac_(config.ransac) {
  const Eigen::Isometry3d mount = planarMountFromParams(config.planar);
  setPlanarFrames(mount, mount);
}

void PoseEstimator::setPlanarFrames(const Eigen::Isometry3d& ground_T_world, const Eigen::Isometry3d& base_T_camera) {
  ground_T_world_ = ground_T_world;
  camera_T_base_ = base_T_camera.inverse();
}

Eigen::Isometry3d PoseEstimator::constrain(const Eigen::Isometry3d& world_T_camera) const {
  if (!config_.planar.enabled) return world_T_camera;
  const Eigen::Isometry3d floor_T_base = ground_T_world_ * world_T_camera * camera_T_base_;
  return ground_T_world_.inverse() * projectToFloor(floor_T_base) * camera_T_base_.inverse();
}

void PoseEstimator::reset() {
  map_.clear();
  pose_ = Eigen::Isometry3d::Identity();
  lost_ = false;
  velocity_ = Eigen::Isometry3d::Identity();
}

void PoseEstimator::matchToModel(const FrameFeatures& frame) {
  const FeatureSet& features = frame.features;
  const int max_distance = config_.effectiveMaxDistance();
  if (config_.matching.guided && !lost_) {
    const Eigen::Isometry3d camera_T_world = (pose_ * velocity_).inverse();
    const CameraModel& cam = frame.camera;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    projected_.clear();
    for (const Eigen::Vector3f& w : model_.points) {
      const Eigen::Vector3d p = camera_T_world * w.cast<double>();
      projected_.push_back(p.z() > 0.1
                               ? Eigen::Vector2f(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy)
                               : Eigen::Vector2f(nan, nan));
    }
    query_pixels_.clear();
    for (const Eigen::Vector3f& p : features.points)
      query_pixels_.push_back(p.z() > 0.0f
                                  ? Eigen::Vector2f(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy)
                                  : Eigen::Vector2f(nan, nan));  // no pixel: matched unguided only
    matchDescriptorsGuided(features.descriptors, query_pixels_, model_.descriptors, projected_,
                           config_.matching.guided_radius, max_distance, matches_);
    if (static_cast<int>(matches_.size()) >= config_.matching.guided_min_matches) return;
  }
  matchDescriptors(features.descriptors, model_.descriptors, max_distance, matches_);
}

void PoseEstimator::buildObservations(const FrameFeatures& frame) {
  observations_.clear();
  const double scale = config_.features.orb_scale;
  for (const DescriptorMatch& m : matches_) {
    const cv::KeyPoint& kp = frame.features.keypoints[m.query];
    PointObservation o;
    o.world = model_.points[m.train].cast<double>();
    // The refiner projects with the plain pinhole model, so it compares with the pixel the back-projection used.
    const Eigen::Vector3f& p = frame.features.points[m.query];
    o.pixel = Eigen::Vector2d(frame.camera.fx * p.x() / p.z() + frame.camera.cx,
                              frame.camera.fy * p.y() / p.z() + frame.camera.cy);
    o.depth = p.z();
    o.pixel_sigma = config_.refine.pixel_sigma * std::pow(scale, std::max(0, kp.octave));
    observations_.push_back(o);
  }
}

FrameResult PoseEstimator::estimate(const FrameFeatures& frame, const Eigen::Isometry3d* motion_prior) {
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
  // No measurement of this frame: the camera moved as the other sensor says (or, without one, not at all).
  const bool usable_prior = motion_prior != nullptr && motion_prior->matrix().allFinite();
  auto unmeasured = [&](TrackingState state, std::string reason) {
    if (usable_prior && initialised()) {
      pose_ = constrain(pose_ * *motion_prior);
      velocity_ = *motion_prior;
      reason += " (pose moved by the motion prior)";
    }
    return finish(state, std::move(reason));
  };
  if (!frame.problem.empty()) {
    if (frame.rejected) return unmeasured(TrackingState::kRejected, frame.problem);
    lost_ = initialised();
    return unmeasured(TrackingState::kLost, frame.problem);
  }

  const FeatureSet& features = frame.features;
  // Whoever filled the frame (a message, a file, a test), its arrays must agree and every point must have
  // measured depth: a point at z <= 0 projects to an infinite pixel.
  if (features.points.size() != features.keypoints.size() ||
      (features.size() > 0 && features.descriptors.rows != static_cast<int>(features.size())))
    return unmeasured(TrackingState::kRejected, "feature arrays disagree in length");
  for (std::size_t i = 0; i < features.points.size(); ++i)
    if (!features.points[i].allFinite() || !(features.points[i].z() > 0.0f))
      return unmeasured(TrackingState::kRejected,
                        "feature point " + std::to_string(i) + " has no positive finite depth");
  if (features.size() > 0) {
    const std::string camera_error = frame.camera.validate();
    if (!camera_error.empty()) return unmeasured(TrackingState::kRejected, camera_error);
  }
  const int needed = config_.ransac.min_correspondences;
  if (!initialised()) {
    if (result.features < needed)
      return finish(TrackingState::kLost, "only " + std::to_string(result.features) + " features with depth");
    matched_landmark_.assign(features.size(), -1);
    const int index = map_.addPose(frame.stamp, pose_, features.points, features.descriptors, matched_landmark_);
    map_.considerKeyframe(index, config_.local_model);
    result.stage_ms[kStageIntegrate] = watch.lap();
    return finish(TrackingState::kTracking, "");
  }

  watch.lap();
  const double radius = config_.local_model.keyframe_radius > 0.0 ? config_.local_model.keyframe_radius
                                                                  : std::numeric_limits<double>::infinity();
  if (lost_) {
    // Recovery: every keyframe near the held pose joins the model (keyframe_radius > 0), or, unbounded, every
    // keyframe at all: the camera may then be anywhere it has been, and an identical place elsewhere in the map
    // may capture it.
    LocalModelParams recovery = config_.local_model;
    recovery.keyframes = static_cast<int>(map_.keyframes().size());
    map_.extractLocalModel(recovery, model_, pose_, radius);
  } else {
    map_.extractLocalModel(config_.local_model, model_, pose_ * velocity_, radius);
  }
  result.model_size = static_cast<int>(model_.size());
  result.stage_ms[kStageLocalModel] = watch.lap();

  matchToModel(frame);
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
    velocity_ = Eigen::Isometry3d::Identity();
    if (result.matches < needed)
      return unmeasured(TrackingState::kLost, "only " + std::to_string(result.matches) + " matches");
    return unmeasured(TrackingState::kLost,
                      "no consistent motion among " + std::to_string(result.matches) + " matches");
  }

  Eigen::Isometry3d measured = fit.transform;
  const std::vector<int>* inliers = &fit.inliers;
  std::vector<int> refined_inliers;
  if (config_.refine.enabled) {
    // Refine on RANSAC's inliers, then let every match with a small residual under the refined pose count.
    buildObservations(frame);
    inlier_observations_.clear();
    for (int k : fit.inliers) inlier_observations_.push_back(observations_[k]);
    const RefineResult refined = refinePose(inlier_observations_, frame.camera, fit.transform, config_.refine);
    if (refined.converged) {
      refined_inliers = selectInliers(observations_, frame.camera, refined.world_T_camera, config_.refine,
                                      config_.refine.scaled_inlier_gate ? refined.scales : NoiseScales());
      if (static_cast<int>(refined_inliers.size()) >= config_.ransac.min_inliers) {
        measured = refined.world_T_camera;
        inliers = &refined_inliers;
        result.inliers = static_cast<int>(refined_inliers.size());
      }
    }
    result.stage_ms[kStageRansac] += watch.lap();
  }

  measured = constrain(measured);
  if (!measured.matrix().allFinite()) {  // never seen; a NaN pose must not reach the map
    lost_ = true;
    return unmeasured(TrackingState::kLost, "the refined pose is not finite");
  }
  const bool recovering = lost_;
  lost_ = false;
  if (!recovering && isStatic(pose_, measured, config_.gate)) return finish(TrackingState::kStatic, "");

  // After a relocalisation the step from the held pose is a jump, not a velocity.
  velocity_ = recovering ? (usable_prior ? *motion_prior : Eigen::Isometry3d::Identity()) : pose_.inverse() * measured;
  pose_ = measured;
  matched_landmark_.assign(features.size(), -1);
  for (int k : *inliers) matched_landmark_[matches_[k].query] = model_.landmark_ids[matches_[k].train];
  const int index = map_.addPose(frame.stamp, pose_, features.points, features.descriptors, matched_landmark_,
                                 config_.local_model.depth_weighted_fusion);
  map_.considerKeyframe(index, config_.local_model);
  if (config_.local_model.cull_stale) map_.cullStale(config_.local_model.frames * config_.local_model.stride);
  result.stage_ms[kStageIntegrate] = watch.lap();
  return finish(recovering ? TrackingState::kRecovered : TrackingState::kTracking, "");
}

}  // namespace kinect_vo
