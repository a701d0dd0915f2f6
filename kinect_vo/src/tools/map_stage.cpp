#include "map_stage.h"

#include <chrono>

#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tracker.h"

namespace kinect_vo {

MapStage::MapStage(const octomap_sink::MapParams& params) : map_(params) {}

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
