// kinect_vo/PoseEstimator, the parts around the frames: TF lookups (the camera mount, the base's odometry for the
// motion prior and for map -> odom), the reset and save services, and dynamic reconfiguration.

#include "pose_estimator_nodelet.h"

#include <tf2_eigen/tf2_eigen.h>

#include <octomap_sink/safe_files.h>

#include "kinect_vo/landmark_io.h"
#include "kinect_vo/vo_schema.h"

namespace kinect_vo {

std::string PoseEstimatorNodelet::lookUp(const std::string& target, const std::string& source, const ros::Time& when,
                                         Eigen::Isometry3d& out, bool& refused) const {
  refused = false;
  try {
    const std::string invalid = convert::fromMsg(tf_buffer_->lookupTransform(target, source, when).transform, out);
    refused = !invalid.empty();
    return invalid;
  } catch (const tf2::TransformException& ex) {
    return ex.what();
  }
}

bool PoseEstimatorNodelet::baseOdometry(const ros::Time& stamp, Eigen::Isometry3d& odom_T_base) const {
  // The base's odometry of this stamp may not have arrived yet: then its newest is the best guess.
  const ros::Time when = tf_buffer_->canTransform(odom_frame_, base_frame_, stamp) ? stamp : ros::Time(0);
  bool refused = false;
  const std::string error = lookUp(odom_frame_, base_frame_, when, odom_T_base, refused);
  if (refused)
    NODELET_WARN_THROTTLE(5.0, "%s -> %s refused for the motion prior: %s", odom_frame_.c_str(), base_frame_.c_str(),
                          error.c_str());
  else if (!error.empty())
    NODELET_DEBUG_THROTTLE(5.0, "no %s -> %s for the motion prior: %s", odom_frame_.c_str(), base_frame_.c_str(),
                           error.c_str());
  return error.empty();
}

bool PoseEstimatorNodelet::resolveMount(const std::string& camera_frame, std::string& why) {
  if (tracker_->hasMount() && camera_frame == tracker_->cameraFrame()) return true;
  Eigen::Isometry3d mount;
  bool refused = false;
  const std::string error = lookUp(base_frame_, camera_frame, ros::Time(0), mount, refused);
  if (error.empty()) {
    tracker_->setMount(mount, camera_frame);
    const Eigen::Vector3d t = mount.translation();
    NODELET_INFO("camera mount %s -> %s: (%.4f, %.4f, %.4f) m", base_frame_.c_str(), camera_frame.c_str(), t.x(), t.y(),
                 t.z());
    return true;
  }
  if (refused) {
    // Never fall back silently on a broken mount: keep refusing until it is fixed.
    why = "the camera mount " + base_frame_ + " -> " + camera_frame + " from TF is refused: " + error;
    NODELET_ERROR_THROTTLE(5.0, "%s", why.c_str());
    return false;
  }
  why = "waiting for the transform " + base_frame_ + " -> " + camera_frame;
  if ((ros::WallTime::now() - mount_wait_start_).toSec() < mount_timeout_) {
    NODELET_WARN_THROTTLE(2.0, "waiting for the transform %s -> %s (is robot_state_publisher running?)",
                          base_frame_.c_str(), camera_frame.c_str());
    return false;
  }
  NODELET_WARN(
      "no transform %s -> %s after %.1f s: using a level camera %.3f m above %s (planar/camera_height, "
      "planar/camera_pitch_deg), as kinect_vo_offline does without a URDF",
      base_frame_.c_str(), camera_frame.c_str(), mount_timeout_, config_.planar.camera_height, base_frame_.c_str());
  tracker_->setMount(planarMountFromParams(config_.planar), camera_frame);
  return true;
}

void PoseEstimatorNodelet::publishMapToOdom(const ros::Time& stamp, const Eigen::Isometry3d& map_T_base) {
  // The base owns odom -> base_footprint; map -> odom is what makes our estimate of the base hold.
  // The base's odometry of this stamp may still be on its way through /tf: wait a little (wall time, so a stopped
  // sim clock cannot hang us), then fall back to the newest one.
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(odom_wait_);
  while (!tf_buffer_->canTransform(odom_frame_, base_frame_, stamp) && ros::WallTime::now() < give_up)
    ros::WallDuration(0.002).sleep();
  const bool at_stamp = tf_buffer_->canTransform(odom_frame_, base_frame_, stamp);
  Eigen::Isometry3d odom_base;
  bool refused = false;
  const std::string error = lookUp(odom_frame_, base_frame_, at_stamp ? stamp : ros::Time(0), odom_base, refused);
  if (!error.empty()) {
    NODELET_WARN_THROTTLE(
        5.0,
        refused ? "%s -> %s refused (%s): map -> odom not published" : "no %s -> %s (%s): map -> odom not published",
        odom_frame_.c_str(), base_frame_.c_str(), error.c_str());
    return;
  }
  if (!at_stamp)
    NODELET_WARN_THROTTLE(5.0, "no %s -> %s at %.3f: using the latest one", odom_frame_.c_str(), base_frame_.c_str(),
                          stamp.toSec());
  geometry_msgs::TransformStamped t = tf2::eigenToTransform(map_T_base * odom_base.inverse());
  t.header.stamp = stamp;
  t.header.frame_id = map_frame_;
  t.child_frame_id = odom_frame_;
  tf_broadcaster_->sendTransform(t);
}

bool PoseEstimatorNodelet::resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  tracker_->reset("reset requested");
  path_.clear();
  res.success = true;
  res.message = "reset: trajectory segment " + std::to_string(tracker_->segment()) + " starts at the origin";
  return true;
}

std::string PoseEstimatorNodelet::outputPath(const std::string& requested, std::string& resolved) const {
  if (requested.empty()) return "no path given";
  const std::string created = makeDirectories(output_directory_);
  if (!created.empty()) return "cannot create output_directory: " + created;
  return octomap_sink::resolveInsideDirectory(output_directory_, requested, resolved);
}

bool PoseEstimatorNodelet::saveTrajectoryService(kinect_vo_msgs::SaveFile::Request& req,
                                                 kinect_vo_msgs::SaveFile::Response& res) {
  std::string path;
  std::string error = outputPath(req.path, path);
  if (error.empty()) try {
      // Frame ids come from outside (any peer can publish feature frames): formatTumTrajectory keeps control
      // characters out of the file, where a newline would start a line of the sender's choosing.
      error = octomap_sink::writeFileAtomically(path, tracker_->trajectoryText());
    } catch (...) {
      error = describeCurrentException();  // e.g. out of memory: the service answers, the manager lives
    }
  res.success = error.empty();
  res.message = res.success
                    ? "wrote " + std::to_string(tracker_->trajectory().size()) + " poses to " + path
                    : "save_trajectory refused '" + octomap_sink::withoutControlCharacters(req.path) + "': " + error;
  if (!res.success)
    NODELET_WARN("%s", res.message.c_str());
  else
    NODELET_INFO("save_trajectory: %s", res.message.c_str());
  return true;
}

bool PoseEstimatorNodelet::saveLandmarksService(kinect_vo_msgs::SaveFile::Request& req,
                                                kinect_vo_msgs::SaveFile::Response& res) {
  std::string path, descriptor_path;
  std::string error = outputPath(req.path, path);
  // The descriptor file sits beside the cloud: it must resolve inside the directory as well (a symlink
  // named like it could lead out).
  if (error.empty()) error = outputPath(descriptorPathFor(path), descriptor_path);
  SavedLandmarks saved;
  if (error.empty()) try {
      collectLandmarks(tracker_->map(), tracker_->anchor(), saved);
      error = saveLandmarks(path, saved, pcd_binary_);
    } catch (...) {
      error = describeCurrentException();
    }
  res.success = error.empty();
  res.message = res.success
                    ? "wrote " + std::to_string(saved.size()) + " landmarks to " + path + " and " + descriptor_path
                    : "save_landmarks refused '" + octomap_sink::withoutControlCharacters(req.path) + "': " + error;
  if (!res.success)
    NODELET_WARN("%s", res.message.c_str());
  else
    NODELET_INFO("save_landmarks: %s", res.message.c_str());
  return true;
}

void PoseEstimatorNodelet::reconfigure(PoseEstimatorConfig& values, uint32_t /*level*/) {
  std::string refused, changes;
  if (!applyLiveChanges(values, config_, refused, changes)) {
    if (!refused.empty()) NODELET_WARN("reconfigure refused (%s): keeping the current settings", refused.c_str());
    return;
  }
  NODELET_INFO("reconfigured: %s", changes.c_str());
  tracker_->reconfigure(config_);  // continues from the current pose in a new segment once the run has started
}

}  // namespace kinect_vo
