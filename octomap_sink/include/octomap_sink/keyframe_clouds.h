#pragma once
// The map follows the back-end's corrections: per keyframe, a voxel-filtered copy of its cloud (camera optical
// frame, at most ~50 kB), so the OctoMap can be rebuilt from corrected keyframe poses and swapped in whole.
// No ROS.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "octomap_sink/occupancy_map.h"

namespace octomap_sink {

/// One point per `voxel` cube (the first one seen) of the finite, z > 0 points of an xyz cloud, at most
/// `max_points` (spread over the cloud when there are more) [m, -].
///
/// The voxels are the cubes [k voxel, (k + 1) voxel) of the cloud's own (camera) frame. The points kept keep
/// their coordinates (not the voxel centre), in the order they came, packed (3 floats each). When more than
/// `max_points` voxels are occupied, points floor(i n / max_points) for i = 0 .. max_points - 1 of the n
/// filtered ones are kept, so the cut is spread over the whole image rather than keeping its top rows.
/// Points more than 2^20 voxels from the camera on an axis (52 km at 0.05 m) are dropped as well.
/// Deterministic: the same cloud gives the same bytes, whatever its stride.
/// Throws std::invalid_argument for a voxel that is not finite and positive, or a null cloud with count > 0
/// or a stride below 3.
std::vector<float> voxelFilterCloud(const float* xyz, std::size_t count, std::size_t stride_floats, double voxel,
                                    std::size_t max_points);

/// What KeyframeClouds::rebuild() did [-].
struct RebuildStats {
  std::size_t keyframes_inserted = 0;
  std::size_t keyframes_without_pose = 0;  ///< pose_of said it does not know the keyframe
  std::size_t keyframes_bad_pose = 0;      ///< the pose OccupancyMap::checkSensorPose() refuses
  std::size_t points_inserted = 0;         ///< rays cast over all keyframes
};

/// The kept keyframe clouds. Copies are cheap: the points are shared (immutable once added), so a snapshot for a
/// background rebuild copies only the index (one entry per keyframe). Not thread-safe; a copy may be read in
/// another thread while the original changes.
class KeyframeClouds {
 public:
  /// Keeps (replaces) keyframe `id`'s cloud: xyz floats in its camera optical frame.
  void add(std::int64_t id, double stamp, std::vector<float> xyz);
  void clear();
  std::size_t size() const { return clouds_.size(); }
  std::size_t bytes() const;  ///< heap bytes of the kept points
  bool has(std::int64_t id) const { return clouds_.count(id) != 0; }
  /// Stamp of keyframe `id`'s cloud [s]; NaN when there is none.
  double stampOf(std::int64_t id) const;

  /// A new map: every kept keyframe cloud whose pose `pose_of` gives (false: not known, left out) inserted at
  /// that pose (map_T_camera) in id order. Stops early, returning false, when `cancel` becomes true.
  ///
  /// `out` is reset first (its parameters are kept), so the result depends only on the clouds, the poses and
  /// out's parameters: the same inputs give the same map bytes. A pose checkSensorPose() refuses leaves that
  /// keyframe out (counted in `stats`); nothing throws for it. `cancel` is read before each keyframe.
  bool rebuild(OccupancyMap& out, const std::function<bool(std::int64_t id, Eigen::Isometry3d& map_T_camera)>& pose_of,
               const std::atomic<bool>* cancel = nullptr, RebuildStats* stats = nullptr) const;

 private:
  struct Cloud {
    double stamp;
    std::shared_ptr<const std::vector<float>> xyz;
  };
  std::map<std::int64_t, Cloud> clouds_;
};

}  // namespace octomap_sink
