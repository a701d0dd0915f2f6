#include "kinect_vo/landmark_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

namespace kinect_vo {

namespace {

// One descriptor row into another matrix of the same width and type: a plain copy (Mat::row().copyTo() builds
// two headers per row, which cost more than the 32 bytes themselves for a model of thousands).
void copyRow(const cv::Mat& from, int from_row, cv::Mat& to, int to_row) {
  std::memcpy(to.ptr(to_row), from.ptr(from_row), from.cols * from.elemSize());
}

// Sorts non-negative ints ascending: least significant digit first, 11 bits per pass; `scratch` is reused.
// The local model's ids (thousands per frame) sort in a few passes instead of n log n comparisons.
void radixSort(std::vector<int>& values, std::vector<int>& scratch) {
  if (values.size() < 256) {
    std::sort(values.begin(), values.end());
    return;
  }
  int max_value = 0;
  for (int v : values) max_value = std::max(max_value, v);
  constexpr int kBits = 11, kBuckets = 1 << kBits;
  scratch.resize(values.size());
  for (int shift = 0; shift < 31 && (max_value >> shift) > 0; shift += kBits) {
    std::array<int, kBuckets + 1> start{};
    for (int v : values) ++start[static_cast<std::size_t>(((v >> shift) & (kBuckets - 1)) + 1)];
    for (int b = 1; b <= kBuckets; ++b) start[static_cast<std::size_t>(b)] += start[static_cast<std::size_t>(b - 1)];
    for (int v : values)
      scratch[static_cast<std::size_t>(start[static_cast<std::size_t>((v >> shift) & (kBuckets - 1))]++)] = v;
    values.swap(scratch);
  }
}

}  // namespace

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
  // A landmark matched twice in this frame (updated_in_frame_) cannot be one appended in it: new landmarks
  // take their descriptor rows in one block at the end, in the order their ids were given.
  appended_rows_.clear();
  if (!points_camera.empty()) {
    // Rows are copied as plain bytes: one row per point, of the width and type the map already holds.
    CV_Assert(descriptors.rows >= static_cast<int>(points_camera.size()) && descriptors.isContinuous());
    if (descriptors_.cols == 0) descriptors_.create(0, descriptors.cols, descriptors.type());
    CV_Assert(descriptors.cols == descriptors_.cols && descriptors.type() == descriptors_.type());
  }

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
      copyRow(descriptors, static_cast<int>(i), descriptors_, id);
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
        copyRow(descriptors, static_cast<int>(i), descriptors_, id);
        last_model_stamp_[id] = -1;
      } else {
        id = static_cast<int>(landmarks_.size());
        landmarks_.push_back(landmark);
        position_sums_.push_back(weight * world.cast<double>());
        weight_sums_.push_back(weight);
        appended_rows_.push_back(static_cast<int>(i));
        last_model_stamp_.push_back(-1);
        updated_in_frame_.push_back(-1);
        in_keyframe_.push_back(false);
      }
      ++live_landmarks_;
    }
    updated_in_frame_[id] = pose_index;
    record.landmark_ids.push_back(id);
  }
  if (!appended_rows_.empty()) {
    const int first = descriptors_.rows;
    const std::size_t rows = static_cast<std::size_t>(first) + appended_rows_.size();
    // Mat::resize reserves exactly what it needs: grow by half so the map is not copied on every frame.
    descriptors_.reserve(std::max(rows, static_cast<std::size_t>(first) * 3 / 2));
    descriptors_.resize(rows);
    for (std::size_t k = 0; k < appended_rows_.size(); ++k)
      copyRow(descriptors, appended_rows_[k], descriptors_, first + static_cast<int>(k));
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
                                    const Eigen::Isometry3d& predicted, double keyframe_radius) {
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
      const double distance = (pose.translation() - predicted.translation()).norm();
      if (!(distance <= keyframe_radius)) continue;
      const double cost = angleBetween(pose, predicted) * 180.0 / M_PI + 10.0 * distance;
      ranked.emplace_back(cost, k);
    }
    const std::size_t count = std::min<std::size_t>(params.keyframes, ranked.size());
    std::partial_sort(ranked.begin(), ranked.begin() + count, ranked.end());
    for (std::size_t i = 0; i < count; ++i) take(ranked[i].second);
  }
  // Oldest landmarks first keeps the model's row order stable between frames.
  radixSort(model.landmark_ids, sort_scratch_);
  model.descriptors.create(static_cast<int>(model.landmark_ids.size()), descriptors_.cols, CV_8U);
  model.points.reserve(model.landmark_ids.size());
  for (std::size_t k = 0; k < model.landmark_ids.size(); ++k) {
    const int id = model.landmark_ids[k];
    ++landmarks_[id].seen;
    model.points.push_back(landmarks_[id].position);
    copyRow(descriptors_, id, model.descriptors, static_cast<int>(k));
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
