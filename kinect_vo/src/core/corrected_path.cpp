#include "kinect_vo/corrected_path.h"

#include <algorithm>

namespace kinect_vo {

CorrectedPath::CorrectedPath(std::size_t max_poses) : max_poses_(std::max<std::size_t>(1, max_poses)) {}

void CorrectedPath::add(double stamp, std::int64_t keyframe_id, const Eigen::Isometry3d& fixed_T_pose,
                        const Eigen::Isometry3d& map_T_fixed) {
  Pose pose;
  pose.stamp = stamp;
  pose.keyframe_id = keyframe_id;
  pose.fixed_T_pose = fixed_T_pose;
  pose.map_T_pose = map_T_fixed * fixed_T_pose;
  poses_.push_back(pose);
  while (poses_.size() > max_poses_) poses_.pop_front();
}

std::size_t CorrectedPath::apply(const BackendSnapshot& snapshot) {
  const std::size_t n = std::min({snapshot.ids.size(), snapshot.raw.size(), snapshot.corrected.size()});
  if (n == 0 || poses_.empty()) return 0;
  // The snapshot's ids ascend (binary search); consecutive poses mostly share a keyframe: one look-up per run.
  std::size_t moved = 0;
  std::int64_t current_id = -1;
  bool have_correction = false;
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  for (Pose& pose : poses_) {
    if (pose.keyframe_id < 0) continue;
    if (pose.keyframe_id != current_id) {
      current_id = pose.keyframe_id;
      const auto begin = snapshot.ids.begin(), end = snapshot.ids.begin() + static_cast<std::ptrdiff_t>(n);
      const auto it = std::lower_bound(begin, end, current_id);
      have_correction = it != end && *it == current_id;
      if (have_correction) {
        const std::size_t i = static_cast<std::size_t>(it - begin);
        correction = snapshot.corrected[i] * snapshot.raw[i].inverse();
        have_correction = correction.matrix().allFinite();
      }
    }
    if (!have_correction) continue;
    pose.map_T_pose = correction * pose.fixed_T_pose;
    ++moved;
  }
  return moved;
}

}  // namespace kinect_vo
