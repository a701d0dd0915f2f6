// kinect_vo/PoseEstimator, the parts around the frames: TF lookups (the camera mount, the base's odometry for the
// motion prior and for map -> odom), the back-end's outputs (vo/keyframe_graph, vo/loop_markers, diagnostics), the
// reset and save services, and dynamic reconfiguration.

#include "pose_estimator_nodelet.h"

#include <boost/make_shared.hpp>
#include <tf2_eigen/tf2_eigen.h>

#include <octomap_sink/safe_files.h>

#include "kinect_vo/landmark_io.h"
#include "kinect_vo/vo_schema.h"

namespace kinect_vo {
namespace {

// The files save_trajectory writes beside the corrected trajectory DIR/NAME.EXT (documented in config/nodelets.yaml):
// DIR/NAME_vo.EXT (the raw odometry) and, with the back-end, the pose graph DIR/PREFIXpose_graph.g2o and its
// pose-to-landmark references DIR/PREFIXpose_graph_landmarks.txt, PREFIX empty for NAME "trajectory" (the offline
// runner's names) and NAME_ otherwise, so two saves into one directory keep apart.
struct TrajectoryFiles {
  std::string vo, graph, landmarks;
};

TrajectoryFiles trajectoryFilesBeside(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  const std::size_t name_start = slash == std::string::npos ? 0 : slash + 1;
  std::size_t dot = path.rfind('.');
  if (dot == std::string::npos || dot <= name_start) dot = path.size();  // no extension (or a dot file)
  const std::string directory = path.substr(0, name_start), name = path.substr(name_start, dot - name_start);
  const std::string prefix = name == "trajectory" ? "" : name + "_";
  return {directory + name + "_vo" + path.substr(dot), directory + prefix + "pose_graph.g2o",
          directory + prefix + "pose_graph_landmarks.txt"};
}

}  // namespace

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

void PoseEstimatorNodelet::startBackendOutputs(ros::NodeHandle& nh) {
  const Backend* backend = tracker_->backend();
  if (!backend) {
    NODELET_INFO("back-end off (backend/enabled false): no loop closure; vo/path is the raw odometry");
    return;
  }
  // Latched: a map server or rviz that starts late still gets the graph as it is. Queue 10: in lock-step a burst
  // of revisions must not drop one (each is a correction the map and the tests follow).
  keyframe_graph_pub_ = nh.advertise<kinect_vo_msgs::KeyframeGraph>("vo/keyframe_graph", 10, true);
  loop_markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("vo/loop_markers", 1);
  backend_timer_ = nh.createWallTimer(ros::WallDuration(loop_markers_rate_ > 0 ? 1.0 / loop_markers_rate_ : 1.0),
                                      &PoseEstimatorNodelet::backendTimer, this);
  diagnostics_.add("back-end", [backend](diagnostic_updater::DiagnosticStatusWrapper& s) {
    const BackendStatus b = backend->status();  // thread-safe
    s.summary(diagnostic_msgs::DiagnosticStatus::OK,
              std::to_string(b.keyframes) + " keyframes, " + std::to_string(b.loops_accepted) + " loops accepted");
    s.add("keyframes", b.keyframes);
    s.add("loops found", b.loops_found);
    s.add("loops accepted", b.loops_accepted);
    s.add("loops rejected", b.loops_rejected);
    s.add("optimisations", b.optimisations);
    s.add("revision", b.revision);
    s.add("keyframes queued", b.queued);
    s.add("last loop query [ms]", b.last_query_ms);
    s.add("last optimisation [ms]", b.last_optimise_ms);
  });
  NODELET_INFO("back-end on (%s): corrected poses in %s (%s); publishes %s, %s (%.1f Hz)",
               tracker_->params().backend_inline ? "inline: lock-step, deterministic" : "on its own thread",
               map_frame_.c_str(),
               publish_map_to_odom_ ? "map -> odom from the corrected base and the base's odometry"
                                    : "map -> odom is the correction",
               keyframe_graph_pub_.getTopic().c_str(), loop_markers_pub_.getTopic().c_str(), loop_markers_rate_);
}

void PoseEstimatorNodelet::publishPath(const ros::Time& stamp) {
  const nav_msgs::PathPtr path = boost::make_shared<nav_msgs::Path>();
  path->header.stamp = stamp;
  path->header.frame_id = tracker_->backend() ? map_frame_ : fixed_frame_;
  path->poses.reserve(path_.poses().size());
  for (const CorrectedPath::Pose& p : path_.poses()) {
    geometry_msgs::PoseStamped pose;
    pose.header.stamp = ros::Time(p.stamp);
    pose.header.frame_id = path->header.frame_id;
    if (convert::toMsg(p.map_T_pose, pose.pose)) path->poses.push_back(pose);
  }
  path_pub_.publish(path);
  last_path_pub_ = stamp;
  path_changed_ = false;
}

bool PoseEstimatorNodelet::updateBackendOutputs() {
  const Backend* backend = tracker_->backend();
  if (!backend) return false;
  const BackendStatus status = backend->status();
  if (have_snapshot_ && status.revision == snapshot_.revision && status.keyframes == snapshot_.ids.size() &&
      tracker_->segment() == snapshot_segment_)
    return false;
  BackendSnapshot next = backend->snapshot();
  if (next.ids.empty() && (!have_snapshot_ || snapshot_.ids.empty())) return false;  // nothing to show yet
  if (!have_snapshot_ || next.revision != snapshot_.revision) path_changed_ = true;
  path_.apply(next);
  snapshot_ = std::move(next);
  have_snapshot_ = true;
  snapshot_segment_ = tracker_->segment();

  const kinect_vo_msgs::KeyframeGraphPtr graph = boost::make_shared<kinect_vo_msgs::KeyframeGraph>();
  const std::string invalid = convert::toMsg(snapshot_, *graph);
  if (!invalid.empty()) {
    NODELET_ERROR_THROTTLE(5.0, "%s: vo/keyframe_graph not published", invalid.c_str());
    return true;
  }
  graph->header.stamp = snapshot_.stamps.empty() ? last_stamp_ : ros::Time(snapshot_.stamps.back());
  graph->header.frame_id = map_frame_;
  graph->fixed_frame = fixed_frame_;
  graph->segment = snapshot_segment_;
  keyframe_graph_pub_.publish(graph);
  return true;
}

void PoseEstimatorNodelet::backendTimer(const ros::WallTimerEvent&) {
  try {
    updateBackendOutputs();
    if (path_changed_ && path_pub_.getNumSubscribers() > 0 && !last_stamp_.isZero()) publishPath(last_stamp_);
    if (!have_snapshot_ || loop_markers_rate_ <= 0 || loop_markers_pub_.getNumSubscribers() == 0) return;
    std_msgs::Header header;
    header.stamp = snapshot_.stamps.empty() ? last_stamp_ : ros::Time(snapshot_.stamps.back());
    header.frame_id = map_frame_;
    const visualization_msgs::MarkerArrayPtr markers = boost::make_shared<visualization_msgs::MarkerArray>();
    convert::loopMarkersToMsg(snapshot_, header, *markers);
    loop_markers_pub_.publish(markers);
  } catch (...) {  // the timer runs on the manager's thread as well
    NODELET_ERROR_THROTTLE(5.0, "back-end outputs failed: %s", describeCurrentException().c_str());
  }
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

std::string PoseEstimatorNodelet::saveTrajectories(const std::string& path, std::string& written) {
  // Every name must resolve inside output_directory on its own (a symlink named like a sibling could lead out).
  const TrajectoryFiles beside = trajectoryFilesBeside(path);
  TrajectoryFiles files;
  std::string error = outputPath(beside.vo, files.vo);
  const Backend* backend = tracker_->backend();
  if (backend && error.empty()) error = outputPath(beside.graph, files.graph);
  if (backend && error.empty()) error = outputPath(beside.landmarks, files.landmarks);
  if (!error.empty()) return error;
  // Frame ids come from outside (any peer can publish feature frames): formatTumTrajectory keeps control
  // characters out of the file, where a newline would start a line of the sender's choosing.
  if (!backend) {
    error = octomap_sink::writeFileAtomically(path, tracker_->trajectoryText());
    if (error.empty()) error = octomap_sink::writeFileAtomically(files.vo, tracker_->trajectoryText());
    written = std::to_string(tracker_->trajectory().size()) + " poses to " + path + " (and " + files.vo + ")";
    return error;
  }
  tracker_->finishBackend();  // the keyframes still queued belong in the graph that is saved
  error = octomap_sink::writeFileAtomically(path, tracker_->correctedTrajectoryText());
  if (error.empty()) error = octomap_sink::writeFileAtomically(files.vo, tracker_->trajectoryText());
  if (error.empty()) error = octomap_sink::writeFileAtomically(files.graph, backend->poseGraphG2o());
  if (error.empty()) error = octomap_sink::writeFileAtomically(files.landmarks, backend->landmarkReferences());
  const BackendStatus status = backend->status();
  written = std::to_string(tracker_->trajectory().size()) + " corrected poses to " + path + ", the raw ones to " +
            files.vo + ", the graph of " + std::to_string(status.keyframes) + " keyframes (" +
            std::to_string(status.loops_accepted) + " loops) to " + files.graph + " and " + files.landmarks;
  return error;
}

bool PoseEstimatorNodelet::saveTrajectoryService(kinect_vo_msgs::SaveFile::Request& req,
                                                 kinect_vo_msgs::SaveFile::Response& res) {
  std::string path, written;
  std::string error = outputPath(req.path, path);
  if (error.empty()) try {
      error = saveTrajectories(path, written);
    } catch (...) {
      error = describeCurrentException();  // e.g. out of memory: the service answers, the manager lives
    }
  res.success = error.empty();
  res.message = res.success
                    ? "wrote " + written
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
