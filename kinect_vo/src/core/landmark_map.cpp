#include "kinect_vo/landmark_map.h"

#include <algorithm>
#include <cmath>

namespace kinect_vo {

int LandmarkMap::addPose(double stamp, const Eigen::Isometry3d& world_T_camera,
                         const std::vector<Eigen::Vector3f>& points_camera, const cv::Mat& descriptors,
                         const std::vector<int>& matched_landmark, bool depth_weighted) {
  const int pose_index = static_cast<int>(poses_.size());
  PoseRecord record;
  record.stamp = stamp;
  record.world_T_camera = world_T_camera;
  record.landmark_ids.reserve(points_camera.size());
  const Eigen::Matrix3f r = world_T_camera.linear().cast<float>();
  const Eigen::Vector3f t = world_T_camera.translation().cast<float>();

  for (std::size_t i = 0; i < points_camera.size(); ++i) {
    const Eigen::Vector3f world = r * points_camera[i] + t;
    const double z = std::max(0.1f, points_camera[i].z());
    const double weight = depth_weighted ? 1.0 / (z * z * z * z) : 1.0;
    int id = i < matched_landmark.size() ? matched_landmark[i] : -1;
    if (id >= 0 && id < static_cast<int>(landmarks_.size()) && updated_in_frame_[id] != pose_index) {
      Landmark& landmark = landmarks_[id];
      position_sums_[id] += weight * world.cast<double>();
      weight_sums_[id] += weight;
      ++landmark.observations;
      ++landmark.matched;
      landmark.position = (position_sums_[id] / weight_sums_[id]).cast<float>();
      landmark.last_frame = pose_index;
      descriptors.row(static_cast<int>(i)).copyTo(descriptors_.row(id));
    } else {
      Landmark landmark;
      landmark.position = world;
      landmark.observations = 1;
      landmark.last_frame = pose_index;
      if (!free_slots_.empty()) {  // reuse a culled slot before growing
        id = free_slots_.back();
        free_slots_.pop_back();
        landmarks_[id] = landmark;
        in_keyframe_[id] = false;
        position_sums_[id] = weight * world.cast<double>();
        weight_sums_[id] = weight;
        descriptors.row(static_cast<int>(i)).copyTo(descriptors_.row(id));
        last_model_stamp_[id] = -1;
      } else {
        id = static_cast<int>(landmarks_.size());
        landmarks_.push_back(landmark);
        position_sums_.push_back(weight * world.cast<double>());
        weight_sums_.push_back(weight);
        descriptors_.push_back(descriptors.row(static_cast<int>(i)));
        last_model_stamp_.push_back(-1);
        updated_in_frame_.push_back(-1);
        in_keyframe_.push_back(false);
      }
      ++live_landmarks_;
    }
    updated_in_frame_[id] = pose_index;
    record.landmark_ids.push_back(id);
  }
  poses_.push_back(std::move(record));
  return pose_index;
}

void LandmarkMap::cullStale(int window) {
  const int old = static_cast<int>(poses_.size()) - 1 - window;
  if (old < 0 || culled_up_to_ > old) return;
  for (int p = std::max(0, culled_up_to_); p <= old; ++p) {
    if (std::find(keyframes_.begin(), keyframes_.end(), p) != keyframes_.end()) continue;
    std::vector<int>& ids = poses_[p].landmark_ids;
    for (int id : ids) {
      Landmark& landmark = landmarks_[id];
      // Last seen by a pose that will never be in a local model again, and no keyframe holds it: nothing
      // can match it any more.
      if (landmark.alive() && landmark.last_frame == p && !in_keyframe_[id]) {
        landmark.observations = 0;
        free_slots_.push_back(id);
        --live_landmarks_;
      }
    }
    // Nothing reads a culled pose's observations again (it is neither recent nor a keyframe, and only the
    // newest pose can become one): freeing them keeps the pose vector at ~160 bytes per frame instead of
    // ~2 KB (measured: 230 MB per hour at 30 Hz before, see config/nodelets.yaml).
    std::vector<int>().swap(ids);
  }
  culled_up_to_ = old + 1;
}

namespace {

double angleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d r = a.linear().transpose() * b.linear();
  return std::acos(std::max(-1.0, std::min(1.0, (r.trace() - 1.0) / 2.0)));
}

}  // namespace

bool LandmarkMap::considerKeyframe(int index, const LocalModelParams& params) {
  if (index < 0 || index >= static_cast<int>(poses_.size())) return false;
  const Eigen::Isometry3d& pose = poses_[index].world_T_camera;
  const double max_angle = params.keyframe_angle_deg * M_PI / 180.0;
  for (int k : keyframes_) {
    const Eigen::Isometry3d& other = poses_[k].world_T_camera;
    if (angleBetween(pose, other) < max_angle &&
        (pose.translation() - other.translation()).norm() < params.keyframe_distance)
      return false;
  }
  keyframes_.push_back(index);
  for (int id : poses_[index].landmark_ids) in_keyframe_[id] = true;
  return true;
}

void LandmarkMap::extractLocalModel(const LocalModelParams& params, LocalModel& model,
                                    const Eigen::Isometry3d& predicted) {
  model.landmark_ids.clear();
  model.points.clear();
  model.frames_used = 0;
  ++extraction_counter_;
  auto take = [&](int p) {
    ++model.frames_used;
    for (int id : poses_[p].landmark_ids) {
      if (last_model_stamp_[id] == extraction_counter_) continue;  // already in this model
      last_model_stamp_[id] = extraction_counter_;
      model.landmark_ids.push_back(id);
    }
  };
  const int frames = std::max(1, params.frames), stride = std::max(1, params.stride);
  const int newest = static_cast<int>(poses_.size()) - 1;
  int oldest_recent = newest + 1;
  for (int k = 0, p = newest; k < frames && p >= 0; ++k, p -= stride) {
    take(p);
    oldest_recent = p;
  }
  if (params.keyframes > 0 && !keyframes_.empty()) {
    // Nearest keyframes by view: angle first (a turned camera sees other things), distance as a tie-break.
    std::vector<std::pair<double, int>> ranked;
    for (int k : keyframes_) {
      if (k >= oldest_recent) continue;  // already among the recent poses
      const Eigen::Isometry3d& pose = poses_[k].world_T_camera;
      const double cost = angleBetween(pose, predicted) * 180.0 / M_PI +
                          10.0 * (pose.translation() - predicted.translation()).norm();
      ranked.emplace_back(cost, k);
    }
    const std::size_t count = std::min<std::size_t>(params.keyframes, ranked.size());
    std::partial_sort(ranked.begin(), ranked.begin() + count, ranked.end());
    for (std::size_t i = 0; i < count; ++i) take(ranked[i].second);
  }
  // Oldest landmarks first keeps the model's row order stable between frames.
  std::sort(model.landmark_ids.begin(), model.landmark_ids.end());
  model.descriptors.create(static_cast<int>(model.landmark_ids.size()), descriptors_.cols, CV_8U);
  model.points.reserve(model.landmark_ids.size());
  for (std::size_t k = 0; k < model.landmark_ids.size(); ++k) {
    const int id = model.landmark_ids[k];
    ++landmarks_[id].seen;
    model.points.push_back(landmarks_[id].position);
    descriptors_.row(id).copyTo(model.descriptors.row(static_cast<int>(k)));
  }
}

void LandmarkMap::clear() {
  landmarks_.clear();
  position_sums_.clear();
  weight_sums_.clear();
  descriptors_.release();
  poses_.clear();
  keyframes_.clear();
  free_slots_.clear();
  in_keyframe_.clear();
  live_landmarks_ = 0;
  culled_up_to_ = 0;
  last_model_stamp_.clear();
  updated_in_frame_.clear();
  extraction_counter_ = 0;
}

}  // namespace kinect_vo
