#pragma once
// The map follows the back-end's corrections: per keyframe, a voxel-filtered copy of its cloud (camera optical
// frame, at most ~50 kB), so the OctoMap can be rebuilt from corrected keyframe poses and swapped in whole.
// No ROS.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "octomap_sink/occupancy_map.h"

namespace octomap_sink {

/// One point per `voxel` cube (the first one seen) of the finite, z > 0 points of an xyz cloud, at most
/// `max_points` (spread over the cloud when there are more) [m, -].
std::vector<float> voxelFilterCloud(const float* xyz, std::size_t count, std::size_t stride_floats, double voxel,
                                    std::size_t max_points);

class KeyframeClouds {
 public:
  /// Keeps (replaces) keyframe `id`'s cloud: xyz floats in its camera optical frame.
  void add(std::int64_t id, double stamp, std::vector<float> xyz);
  void clear();
  std::size_t size() const { return clouds_.size(); }
  std::size_t bytes() const;  ///< heap bytes of the kept points
  bool has(std::int64_t id) const { return clouds_.count(id) != 0; }

  /// A new map: every kept keyframe cloud whose pose `pose_of` gives (false: not known, left out) inserted at
  /// that pose (map_T_camera) in id order. Stops early, returning false, when `cancel` becomes true.
  bool rebuild(OccupancyMap& out, const std::function<bool(std::int64_t id, Eigen::Isometry3d& map_T_camera)>& pose_of,
               const std::atomic<bool>* cancel = nullptr) const;

 private:
  struct Cloud {
    double stamp;
    std::vector<float> xyz;
  };
  std::map<std::int64_t, Cloud> clouds_;
};

}  // namespace octomap_sink
