#pragma once
// The map stage of the offline runner (METHOD.md 11.8, thread 4): each tracked frame's organised cloud goes
// into octomap_sink's occupancy map (its ROS-free core) at the frame's pose. No ROS.
//
// Frames: the map frame is the tracker's fixed frame (odom, z up as REP-103 reads an OctoMap: the first camera
// pose is the camera mount, see tracker.h), exactly as the graph's map server gets it on vo/camera_pose.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <octomap_sink/keyframe_clouds.h>
#include <octomap_sink/occupancy_map.h>

#include "kinect_vo/backend.h"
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

  /// The back-end is on: keep each keyframe's cloud voxel-filtered (octomap_sink::voxelFilterCloud) for
  /// rebuildAtKeyframes [m, -].
  void keepKeyframeClouds(double voxel, int max_points);
  /// Keeps keyframe `id`'s cloud (when keepKeyframeClouds was called and the cloud is usable).
  void addKeyframeCloud(std::int64_t id, double stamp, const cv::Mat& cloud);
  /// Replaces the map by one rebuilt from the kept keyframe clouds at `snapshot`'s corrected poses (through
  /// throughPoseMessage, as the map server gets them), so the map follows the corrections. False (the map left as
  /// it is) when no keyframe cloud was kept.
  bool rebuildAtKeyframes(const BackendSnapshot& snapshot);
  const octomap_sink::KeyframeClouds& keyframeClouds() const { return keyframe_clouds_; }
  /// Time of rebuildAtKeyframes [ms] (0: not rebuilt).
  double rebuildMs() const { return rebuild_ms_; }

  const octomap_sink::OccupancyMap& map() const { return rebuilt_ ? *rebuilt_ : map_; }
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
  octomap_sink::MapParams params_;
  octomap_sink::OccupancyMap map_;
  std::unique_ptr<octomap_sink::OccupancyMap> rebuilt_;
  bool keep_keyframe_clouds_ = false;
  double cloud_voxel_ = 0.05;
  int cloud_max_points_ = 4000;
  octomap_sink::KeyframeClouds keyframe_clouds_;
  double rebuild_ms_ = 0.0;
  std::vector<double> insert_ms_;
  double last_insert_ms_ = 0.0, last_insert_cpu_ms_ = 0.0;
  std::size_t skipped_untracked_ = 0, skipped_no_cloud_ = 0;
};

}  // namespace kinect_vo
