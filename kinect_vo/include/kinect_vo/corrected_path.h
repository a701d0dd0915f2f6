#pragma once
// The newest poses of a run as the back-end corrects them (what the pose estimator publishes on vo/path). Each pose
// hangs from the keyframe it was tracked against (TrackedFrame::keyframe_id) and is corrected the way that
// keyframe is: map_T_pose = map_T_fixed(keyframe) * fixed_T_pose, with map_T_fixed(keyframe) = corrected * raw^-1
// of the keyframe in a snapshot (the rule Tracker::correctedTrajectoryPoses applies to the whole record). A new
// snapshot moves every kept pose whose keyframe it holds; the others keep the correction they came with. Keeping
// only the newest poses bounds the work per snapshot, where the whole record can hold a million poses. No ROS;
// not thread-safe (one caller thread).

#include <cstddef>
#include <cstdint>
#include <deque>

#include <Eigen/Geometry>

#include "kinect_vo/backend.h"

namespace kinect_vo {

class CorrectedPath {
 public:
  struct Pose {
    double stamp = 0.0;             ///< [s]
    std::int64_t keyframe_id = -1;  ///< the keyframe it hangs from; -1: none (before the first keyframe)
    Eigen::Isometry3d fixed_T_pose = Eigen::Isometry3d::Identity();  ///< the VO's raw pose [m]
    Eigen::Isometry3d map_T_pose = Eigen::Isometry3d::Identity();    ///< corrected [m]
  };

  /// Keeps at most `max_poses` poses (the oldest go first); 0 means 1.
  explicit CorrectedPath(std::size_t max_poses = 10000);

  /// Appends a pose with the correction `map_T_fixed` it has now (identity without a back-end) [m].
  void add(double stamp, std::int64_t keyframe_id, const Eigen::Isometry3d& fixed_T_pose,
           const Eigen::Isometry3d& map_T_fixed);
  /// Re-expresses every kept pose whose keyframe `snapshot` holds at that keyframe's correction. A keyframe whose
  /// correction is not finite leaves its poses as they are. Returns the number of poses moved [-].
  std::size_t apply(const BackendSnapshot& snapshot);
  void clear() { poses_.clear(); }

  const std::deque<Pose>& poses() const { return poses_; }
  std::size_t maxPoses() const { return max_poses_; }

 private:
  std::size_t max_poses_;
  std::deque<Pose> poses_;
};

}  // namespace kinect_vo
