#pragma once
// The map stage of the offline runner (METHOD.md 11.8, thread 4): each tracked frame's organised cloud goes
// into octomap_sink's occupancy map (its ROS-free core) at the frame's pose. No ROS.
//
// Frames: the map frame is the tracker's fixed frame (odom, z up as REP-103 reads an OctoMap: the first camera
// pose is the camera mount, see tracker.h), exactly as the graph's map server gets it on vo/camera_pose.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <octomap_sink/occupancy_map.h>

#include "kinect_vo/tracking_types.h"

namespace kinect_vo {

class MapStage {
 public:
  /// Throws std::invalid_argument when params.validate() is not empty (as OccupancyMap does).
  explicit MapStage(const octomap_sink::MapParams& params);

  /// Ray-casts `cloud` (CV_32FC3, organised, camera optical frame [m], NaN where there is no depth) into the
  /// map at `fixed_T_camera` (the tracker's output for the frame) when the frame was tracked (TRACKING, STATIC,
  /// RECOVERED). The pose goes through throughPoseMessage first, as the graph's does on its way to the map
  /// server, so both paths insert from the same bits. LOST and REJECTED frames never enter the map: their pose
  /// is only the last one held; nor does a non-finite pose. Returns true when inserted, and then times the
  /// insertion (insertMs()). An empty cloud or one of another type is skipped.
  bool add(const FrameResult& result, const Eigen::Isometry3d& fixed_T_camera, const cv::Mat& cloud);

  const octomap_sink::OccupancyMap& map() const { return map_; }
  /// Wall time of every insertion, in order [ms].
  const std::vector<double>& insertMs() const { return insert_ms_; }
  /// Time of the last insertion [ms]; 0 when the last add() inserted nothing.
  double lastInsertMs() const { return last_insert_ms_; }
  /// CPU time of the calling thread in the last insertion [ms] (wall time less what other processes took).
  double lastInsertCpuMs() const { return last_insert_cpu_ms_; }
  /// Frames add() refused because they were not tracked, or had no usable cloud [-].
  std::size_t skippedUntracked() const { return skipped_untracked_; }
  std::size_t skippedNoCloud() const { return skipped_no_cloud_; }

 private:
  octomap_sink::OccupancyMap map_;
  std::vector<double> insert_ms_;
  double last_insert_ms_ = 0.0, last_insert_cpu_ms_ = 0.0;
  std::size_t skipped_untracked_ = 0, skipped_no_cloud_ = 0;
};

}  // namespace kinect_vo
