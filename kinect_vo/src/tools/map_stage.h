#pragma once
// The map stage of the offline runner (METHOD.md 11.8, thread 4): each tracked frame's organised cloud goes
// into octomap_sink's occupancy map (its ROS-free core) at the frame's pose. No ROS.
//
// Frames: the visual odometry's world is the first camera's optical frame (x right, y down, z forward); an
// OctoMap is read z up (REP-103), so the map frame is that camera's position with x forward, y left, z up.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <octomap_sink/OccupancyMap.h>

#include "kinect_vo/tracking_types.h"

namespace kinect_vo {

/// Pose of the first camera's optical frame in the map frame: a pure rotation (optical z -> map x,
/// optical x -> map -y, optical y -> map -z).
Eigen::Isometry3d mapTWorld();

class MapStage {
 public:
  /// Throws std::invalid_argument when params.validate() is not empty (as OccupancyMap does).
  explicit MapStage(const octomap_sink::MapParams& params);

  /// Ray-casts `cloud` (CV_32FC3, organised, camera optical frame [m], NaN where there is no depth) into the
  /// map at `result.world_T_camera` when the frame was tracked (TRACKING, STATIC, RECOVERED). LOST and
  /// REJECTED frames never enter the map: their pose is only the last one held. Returns true when inserted,
  /// and then times the insertion (insertMs()). An empty cloud or one of another type is skipped.
  bool add(const FrameResult& result, const cv::Mat& cloud);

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
