#pragma once
// The camera mount (base frame -> camera optical frame) read from a URDF file with urdfdom, the way
// robot_state_publisher puts it into TF for the graph: the product of the fixed joints' origins. No ROS.

#include <string>

#include <Eigen/Geometry>

namespace kinect_vo {

/// base_T_camera [m] between the links `base_frame` and `camera_frame` of the URDF file `path` (any two links
/// of its tree: through their common ancestor). An empty `camera_frame` picks the one link whose name ends in
/// "rgb_optical_frame" and writes its name back. Returns an empty string on success, else why not (file
/// unreadable or not a URDF, a link missing, a non-fixed joint on the way: such a mount needs joint states,
/// a non-finite or non-unit origin); `base_T_camera` and `camera_frame` are then untouched.
std::string cameraMountFromUrdf(const std::string& path, const std::string& base_frame, std::string& camera_frame,
                                Eigen::Isometry3d& base_T_camera);

}  // namespace kinect_vo
