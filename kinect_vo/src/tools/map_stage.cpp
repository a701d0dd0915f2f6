#include "map_stage.h"

#include <algorithm>
#include <chrono>

#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tracker.h"

namespace kinect_vo {

MapStage::MapStage(const octomap_sink::MapParams& params) : params_(params), map_(params) {}

void MapStage::keepKeyframeClouds(double voxel, int max_points) {
  keep_keyframe_clouds_ = true;
  cloud_voxel_ = voxel;
  cloud_max_points_ = max_points;
}

void MapStage::addKeyframeCloud(std::int64_t id, double stamp, const cv::Mat& cloud) {
  if (!keep_keyframe_clouds_ || cloud.empty() || cloud.type() != CV_32FC3) return;
  const cv::Mat points = cloud.isContinuous() ? cloud : cloud.clone();
  keyframe_clouds_.add(id, stamp,
                       octomap_sink::voxelFilterCloud(points.ptr<float>(), points.total(), 3, cloud_voxel_,
                                                      static_cast<std::size_t>(std::max(1, cloud_max_points_))));
}

bool MapStage::rebuildAtKeyframes(const BackendSnapshot& snapshot) {
  if (keyframe_clouds_.size() == 0) return false;
  const auto start = std::chrono::steady_clock::now();
  auto rebuilt = std::make_unique<octomap_sink::OccupancyMap>(params_);
  const bool done = keyframe_clouds_.rebuild(*rebuilt, [&](std::int64_t id, Eigen::Isometry3d& map_T_camera) {
    const auto it = std::lower_bound(snapshot.ids.begin(), snapshot.ids.end(), id);
    if (it == snapshot.ids.end() || *it != id) return false;
    map_T_camera = throughPoseMessage(snapshot.corrected[static_cast<std::size_t>(it - snapshot.ids.begin())]);
    return true;
  });
  if (!done) return false;
  rebuilt_ = std::move(rebuilt);
  rebuild_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return true;
}

bool MapStage::add(const FrameResult& result, const Eigen::Isometry3d& fixed_T_camera, const cv::Mat& cloud) {
  last_insert_ms_ = last_insert_cpu_ms_ = 0.0;
  if (!result.tracked() || !fixed_T_camera.matrix().allFinite()) {
    ++skipped_untracked_;
    return false;
  }
  if (cloud.empty() || cloud.type() != CV_32FC3) {
    ++skipped_no_cloud_;
    return false;
  }
  // insertCloud reads consecutive points; the front-end's cloud is continuous, a view into one may not be.
  const cv::Mat points = cloud.isContinuous() ? cloud : cloud.clone();
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = StagedPipeline::threadCpuMs();
  map_.insertCloud(points.ptr<float>(), points.total(), 3, throughPoseMessage(fixed_T_camera));
  last_insert_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  last_insert_cpu_ms_ = StagedPipeline::threadCpuMs() - cpu_start;
  insert_ms_.push_back(last_insert_ms_);
  return true;
}

}  // namespace kinect_vo
