// kinect_vo/PoseEstimator: vo/feature_frame -> the core tracker (pose estimator, segments, anchor, restarts,
// relocalisation, twist and covariance, trajectory record; see kinect_vo/tracker.h) -> TF, vo/odometry, vo/path,
// vo/status, vo/landmarks, vo/camera_pose; services to reset and to save the trajectory and the landmark map.
// This file only wires: parameters, TF lookups (the mount base_frame -> camera frame, the base's odometry for the
// motion prior and for map -> odom), messages and services.
//
// Poses: fixed_T_camera = anchor * world_T_camera (tracker.h). A clean start anchors at the URDF's
// base_footprint -> camera transform from TF (the mount), so the base starts at the fixed frame's origin. Without
// that transform after mount_timeout the tracker's fallback mount is used (planarMountFromParams(planar/*): a
// level camera at planar/camera_height), the same one kinect_vo_offline uses without --urdf.

#include <cstdlib>
#include <deque>
#include <memory>
#include <vector>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/PoseStamped.h>
#include <kinect_vo/PoseEstimatorConfig.h>
#include <kinect_vo_msgs/FeatureFrame.h>
#include <kinect_vo_msgs/MessageAddress.h>
#include <kinect_vo_msgs/SaveFile.h>
#include <kinect_vo_msgs/VoStatus.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <octomap_sink/SafeFiles.h>

#include "kinect_vo/landmark_io.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/ros/vo_params.h"
#include "kinect_vo/tracker.h"

namespace kinect_vo {

namespace {

// target_T_source at `when` from `buffer`. Empty on success; else why not, with `refused` set when TF has the
// transform but it is unusable (a broken URDF or a rogue publisher), clear when TF does not have it.
std::string lookUp(const tf2_ros::Buffer& buffer, const std::string& target, const std::string& source,
                   const ros::Time& when, Eigen::Isometry3d& out, bool& refused) {
  refused = false;
  try {
    const std::string invalid = convert::fromMsg(buffer.lookupTransform(target, source, when).transform, out);
    refused = !invalid.empty();
    return invalid;
  } catch (const tf2::TransformException& ex) {
    return ex.what();
  }
}

}  // namespace

class PoseEstimatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override;
  void frameCallback(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  void handleFrame(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  // Counts gaps in frame_index and publishes the status of `frame` (every frame has one).
  void publishStatus(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame);
  void publish(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame);
  // Resolves `requested` inside output_directory (created if missing); the reason when it cannot.
  std::string outputPath(const std::string& requested, std::string& resolved) const;
  // False while the mount is unknown or invalid; `why` then says what is missing.
  bool resolveMount(const std::string& camera_frame, std::string& why);
  void publishMapToOdom(const ros::Time& stamp, const Eigen::Isometry3d& map_T_base);
  bool resetService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool saveTrajectoryService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  bool saveLandmarksService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  void reconfigure(PoseEstimatorConfig& values, uint32_t level);
  void checkInput(const ros::WallTimerEvent&);

  // Parameters (fixed after onInit).
  std::string odom_frame_ = "odom", map_frame_ = "map", base_frame_ = "base_footprint", fixed_frame_;
  bool publish_tf_ = true, publish_map_to_odom_ = false;
  double mount_timeout_ = 5.0;            // [s] wall
  double odom_wait_ = 0.1;                // [s] wall
  double landmarks_period_ = 1.0;         // [s]
  double path_period_ = 0.5;              // [s]
  int path_max_poses_ = 10000;            // [-]
  std::string output_directory_;          // save_trajectory / save_landmarks write only inside it
  bool pcd_binary_ = true;
  bool debug_addresses_ = false;
  bool base_motion_prior_ = true;

  ros::Subscriber frame_sub_;
  ros::Publisher odom_pub_, path_pub_, status_pub_, landmarks_pub_, camera_pose_pub_, address_pub_;
  ros::ServiceServer reset_srv_, save_trajectory_srv_, save_landmarks_srv_;
  ros::WallTimer input_watchdog_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  StreamDiagnostics diagnostics_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<PoseEstimatorConfig>> reconfigure_server_;

  // Everything below runs in this nodelet's single-threaded callback queue (frames, services, reconfigure).
  VoConfig config_;
  std::unique_ptr<Tracker> tracker_;
  FrameFeatures features_;
  ros::WallTime mount_wait_start_;
  std::deque<geometry_msgs::PoseStamped> path_;
  bool have_last_ = false;
  ros::Time last_landmarks_pub_, last_path_pub_;
  uint32_t last_index_ = 0;
  uint32_t gaps_ = 0;               // frames missing between the front-end and us [-]
  uint32_t upstream_dropped_ = 0;   // the front-end's own count [-]
  kinect_vo_msgs::VoStatus last_status_;
  ros::WallTime last_frame_wall_;
};

void PoseEstimatorNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  auto frame_param = [&](const char* name, std::string& value) {
    pnh.param(name, value, value);
    value = convert::normaliseFrameId(value);
  };
  frame_param("odom_frame", odom_frame_);
  frame_param("map_frame", map_frame_);
  frame_param("base_frame", base_frame_);
  pnh.param("publish_tf", publish_tf_, publish_tf_);
  pnh.param("publish_map_to_odom", publish_map_to_odom_, publish_map_to_odom_);
  fixed_frame_ = publish_map_to_odom_ ? map_frame_ : odom_frame_;
  pnh.param("mount_timeout", mount_timeout_, mount_timeout_);
  pnh.param("odom_wait", odom_wait_, odom_wait_);
  TrackerParams run;
  run.fixed_frame = fixed_frame_;
  pnh.param("covariance/position", run.position_variance, run.position_variance);
  pnh.param("covariance/orientation", run.orientation_variance, run.orientation_variance);
  pnh.param("covariance/lost", run.lost_variance, run.lost_variance);
  pnh.param("covariance/recovered_factor", run.recovered_factor, run.recovered_factor);
  double landmarks_rate = 1.0, path_rate = 2.0;
  pnh.param("landmarks/publish_rate", landmarks_rate, landmarks_rate);
  pnh.param("landmarks/pcd_binary", pcd_binary_, pcd_binary_);
  pnh.param("path/publish_rate", path_rate, path_rate);
  pnh.param("path/max_poses", path_max_poses_, path_max_poses_);
  pnh.param("trajectory/max_poses", run.trajectory_max_poses, run.trajectory_max_poses);
  output_directory_ = defaultOutputDirectory();
  pnh.param("output_directory", output_directory_, output_directory_);
  if (output_directory_.empty()) output_directory_ = defaultOutputDirectory();
  if (output_directory_.compare(0, 2, "~/") == 0 && std::getenv("HOME") != nullptr)
    output_directory_ = std::getenv("HOME") + output_directory_.substr(1);
  const std::string no_directory = makeDirectories(output_directory_);
  if (!no_directory.empty())
    NODELET_WARN("output_directory: %s (saving fails until it can be created)", no_directory.c_str());
  landmarks_period_ = landmarks_rate > 0 ? 1.0 / landmarks_rate : 1e9;
  path_period_ = path_rate > 0 ? 1.0 / path_rate : 1e9;
  pnh.param("landmark_map_file", run.landmark_map_file, std::string());
  pnh.param("landmark_map/relocalise_frames", run.relocalise_frames, run.relocalise_frames);
  pnh.param("debug/publish_addresses", debug_addresses_, false);
  pnh.param("base_motion_prior", base_motion_prior_, base_motion_prior_);
  double min_rate = 5.0, max_rate = 60.0, max_delay = 1.0;
  pnh.param("diagnostics/min_rate", min_rate, min_rate);
  pnh.param("diagnostics/max_rate", max_rate, max_rate);
  pnh.param("diagnostics/max_delay", max_delay, max_delay);
  if (publish_map_to_odom_ && !publish_tf_)
    NODELET_WARN("publish_map_to_odom is set but publish_tf is false: no map -> odom transform will be published");
  if (!(run.lost_variance > run.position_variance && run.lost_variance > run.orientation_variance))
    NODELET_WARN("covariance/lost (%g) should be far larger than the tracked variances", run.lost_variance);

  const std::string error = readVoConfig(pnh, config_);
  if (!error.empty()) NODELET_ERROR("%s: using the default configuration", error.c_str());
  tracker_.reset(new Tracker(config_, run, [this](Tracker::Severity severity, const std::string& text) {
    if (severity == Tracker::Severity::kInfo) NODELET_INFO("%s", text.c_str());
    else if (severity == Tracker::Severity::kWarning) NODELET_WARN("%s", text.c_str());
    else NODELET_ERROR("%s", text.c_str());
  }));

  tf_buffer_.reset(new tf2_ros::Buffer);
  tf_listener_.reset(new tf2_ros::TransformListener(*tf_buffer_, nh));
  if (publish_tf_) tf_broadcaster_.reset(new tf2_ros::TransformBroadcaster);

  odom_pub_ = nh.advertise<nav_msgs::Odometry>("vo/odometry", 5);
  path_pub_ = nh.advertise<nav_msgs::Path>("vo/path", 1);
  status_pub_ = nh.advertise<kinect_vo_msgs::VoStatus>("vo/status", 10);
  landmarks_pub_ = nh.advertise<sensor_msgs::PointCloud2>("vo/landmarks", 1);
  camera_pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>("vo/camera_pose", 5);
  if (debug_addresses_) address_pub_ = nh.advertise<kinect_vo_msgs::MessageAddress>("vo/debug/received_address", 10);
  reset_srv_ = nh.advertiseService("vo/reset", &PoseEstimatorNodelet::resetService, this);
  save_trajectory_srv_ = nh.advertiseService("vo/save_trajectory", &PoseEstimatorNodelet::saveTrajectoryService, this);
  save_landmarks_srv_ = nh.advertiseService("vo/save_landmarks", &PoseEstimatorNodelet::saveLandmarksService, this);

  diagnostics_.start(nh, pnh, getName(), odom_pub_.getTopic(), min_rate, max_rate, max_delay);
  diagnostics_.add("pose estimator", [this](diagnostic_updater::DiagnosticStatusWrapper& s) {
    // The diagnostics timer shares this nodelet's callback queue, so the status is never half-written here.
    const kinect_vo_msgs::VoStatus status = last_status_;
    const bool bad = status.state == kinect_vo_msgs::VoStatus::LOST || status.state == kinect_vo_msgs::VoStatus::REJECTED;
    s.summary(bad ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK,
              status.state_name.empty() ? "no frame yet" : status.state_name + (status.reason.empty() ? "" : ": " + status.reason));
    s.add("segment", status.segment);
    s.add("frames processed", status.frames_processed);
    s.add("frames dropped", status.dropped_frames);
    s.add("landmarks", status.landmarks);
  });

  reconfigure_server_.reset(new dynamic_reconfigure::Server<PoseEstimatorConfig>(reconfigure_mutex_, pnh));
  PoseEstimatorConfig initial;
  initial.max_distance = config_.matching.max_distance;
  initial.inlier_threshold = config_.ransac.inlier_threshold;
  initial.min_iterations = config_.ransac.min_iterations;
  initial.max_iterations = config_.ransac.max_iterations;
  initial.min_inliers = config_.ransac.min_inliers;
  initial.gate_enabled = config_.gate.enabled;
  initial.gate_translation = config_.gate.translation;
  initial.gate_rotation_deg = config_.gate.rotation_deg;
  reconfigure_server_->updateConfig(initial);
  reconfigure_server_->setCallback(boost::bind(&PoseEstimatorNodelet::reconfigure, this, boost::placeholders::_1, boost::placeholders::_2));

  // Queue 1: a frame that arrives while the previous one is processed replaces the waiting one (a gap in
  // frame_index, counted as dropped).
  frame_sub_ = nh.subscribe("vo/feature_frame", 1, &PoseEstimatorNodelet::frameCallback, this);
  mount_wait_start_ = last_frame_wall_ = ros::WallTime::now();
  input_watchdog_ = nh.createWallTimer(ros::WallDuration(5.0), &PoseEstimatorNodelet::checkInput, this);

  NODELET_INFO("subscribes %s; publishes %s, %s, %s, %s, %s%s; services %s, %s, %s",
               frame_sub_.getTopic().c_str(), odom_pub_.getTopic().c_str(), path_pub_.getTopic().c_str(),
               status_pub_.getTopic().c_str(), landmarks_pub_.getTopic().c_str(), camera_pose_pub_.getTopic().c_str(),
               debug_addresses_ ? (", " + address_pub_.getTopic()).c_str() : "", reset_srv_.getService().c_str(),
               save_trajectory_srv_.getService().c_str(), save_landmarks_srv_.getService().c_str());
  NODELET_INFO("saves only inside output_directory %s; keeps at most %d trajectory poses",
               output_directory_.c_str(), tracker_->params().trajectory_max_poses);
  NODELET_INFO("TF: %s %s -> %s (camera mount from %s -> <camera frame>, %.1f s timeout); fixed frame %s; "
               "covariance tracked %g m^2 / %g rad^2, lost %g; landmarks %.1f Hz (%s PCD), path %.1f Hz max %d poses%s%s",
               publish_tf_ ? "publishes" : "does not publish",
               publish_map_to_odom_ ? map_frame_.c_str() : odom_frame_.c_str(),
               publish_map_to_odom_ ? odom_frame_.c_str() : base_frame_.c_str(), base_frame_.c_str(), mount_timeout_,
               fixed_frame_.c_str(), run.position_variance, run.orientation_variance, run.lost_variance,
               landmarks_rate, pcd_binary_ ? "binary" : "ascii", path_rate, path_max_poses_,
               run.landmark_map_file.empty() ? "" : "; landmark map ", run.landmark_map_file.c_str());
  NODELET_INFO("estimator configuration '%s': Hamming <= %d bits, RANSAC base %d, %.3f m, %d..%d iterations, "
               ">= %d inliers, local model %d poses stride %d, static gate %s %.4f m %.2f deg",
               config_.name.c_str(), config_.effectiveMaxDistance(), config_.ransac.base_size,
               config_.ransac.inlier_threshold, config_.ransac.min_iterations, config_.ransac.max_iterations,
               config_.ransac.min_inliers, config_.local_model.frames, config_.local_model.stride,
               config_.gate.enabled ? "on" : "off", config_.gate.translation, config_.gate.rotation_deg);
  NODELET_INFO("planar mode %s; base motion prior %s", config_.planar.enabled ? "on" : "off",
               base_motion_prior_ && publish_map_to_odom_ ? "on (odom -> base_frame from the base)"
                                                          : "off (needs publish_map_to_odom)");
}


bool PoseEstimatorNodelet::resolveMount(const std::string& camera_frame, std::string& why) {
  if (tracker_->hasMount() && camera_frame == tracker_->cameraFrame()) return true;
  Eigen::Isometry3d mount;
  bool refused = false;
  const std::string error = lookUp(*tf_buffer_, base_frame_, camera_frame, ros::Time(0), mount, refused);
  if (error.empty()) {
    tracker_->setMount(mount, camera_frame);
    const Eigen::Vector3d t = mount.translation();
    NODELET_INFO("camera mount %s -> %s: (%.4f, %.4f, %.4f) m", base_frame_.c_str(), camera_frame.c_str(), t.x(),
                 t.y(), t.z());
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
  NODELET_WARN("no transform %s -> %s after %.1f s: using a level camera %.3f m above %s (planar/camera_height, "
               "planar/camera_pitch_deg), as kinect_vo_offline does without a URDF",
               base_frame_.c_str(), camera_frame.c_str(), mount_timeout_, config_.planar.camera_height,
               base_frame_.c_str());
  tracker_->setMount(planarMountFromParams(config_.planar), camera_frame);
  return true;
}

void PoseEstimatorNodelet::frameCallback(const kinect_vo_msgs::FeatureFrameConstPtr& msg) {
  // The callback thread is the manager's: nothing may escape it.
  try {
    handleFrame(msg);
  } catch (...) {
    const std::string what = describeCurrentException();
    NODELET_ERROR_THROTTLE(5.0, "frame at %.3f failed: %s", msg->header.stamp.toSec(), what.c_str());
    try {
      tracker_->reset("failure while handling a frame");
      path_.clear();
      publishStatus(*msg, tracker_->reject(msg->header.stamp.toSec(), "pose estimator failed: " + what));
    } catch (...) {
      NODELET_ERROR_THROTTLE(5.0, "cannot even report the failure: %s", describeCurrentException().c_str());
    }
  }
}

void PoseEstimatorNodelet::handleFrame(const kinect_vo_msgs::FeatureFrameConstPtr& msg) {
  last_frame_wall_ = ros::WallTime::now();
  if (debug_addresses_) {
    kinect_vo_msgs::MessageAddress address;
    address.header = msg->header;
    address.topic = frame_sub_.getTopic();
    address.address = reinterpret_cast<uintptr_t>(msg.get());
    address_pub_.publish(address);
  }
  const ros::Time stamp = msg->header.stamp;
  std::string no_mount;
  if (!resolveMount(convert::normaliseFrameId(msg->header.frame_id), no_mount)) {
    publishStatus(*msg, tracker_->reject(stamp.toSec(), no_mount));
    return;
  }
  const std::string invalid = convert::fromMsg(*msg, features_);
  if (!invalid.empty()) {
    features_ = FrameFeatures();
    features_.problem = invalid;
    features_.rejected = true;
  }
  features_.stamp = stamp.toSec();
  if (!features_.problem.empty())
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f %s: %s", stamp.toSec(), features_.rejected ? "rejected" : "unusable",
                          features_.problem.c_str());

  // The base's odometry is the motion guess while the camera cannot measure (only with a base that owns
  // odom -> base_frame; without one that transform is our own output). Its newest when this stamp's has not
  // arrived yet.
  Eigen::Isometry3d odom_T_base;
  bool have_odom = false;
  if (base_motion_prior_ && publish_map_to_odom_) {
    const ros::Time when = tf_buffer_->canTransform(odom_frame_, base_frame_, stamp) ? stamp : ros::Time(0);
    bool refused = false;
    const std::string error = lookUp(*tf_buffer_, odom_frame_, base_frame_, when, odom_T_base, refused);
    have_odom = error.empty();
    if (refused)
      NODELET_WARN_THROTTLE(5.0, "%s -> %s refused for the motion prior: %s", odom_frame_.c_str(),
                            base_frame_.c_str(), error.c_str());
    else if (!have_odom)
      NODELET_DEBUG_THROTTLE(5.0, "no %s -> %s for the motion prior: %s", odom_frame_.c_str(), base_frame_.c_str(),
                             error.c_str());
  }
  const TrackedFrame frame = tracker_->track(features_, have_odom ? &odom_T_base : nullptr);
  if (frame.result.state == TrackingState::kLost)
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f LOST: %s", stamp.toSec(), frame.result.reason.c_str());
  publish(*msg, frame);
}

void PoseEstimatorNodelet::publishStatus(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame) {
  if (frame.started_over) path_.clear();
  if (frame.stamps_went_back) last_landmarks_pub_ = last_path_pub_ = ros::Time();
  if (have_last_ && msg.frame_index > last_index_ + 1) gaps_ += msg.frame_index - last_index_ - 1;
  have_last_ = true;
  last_index_ = msg.frame_index;
  upstream_dropped_ = msg.dropped_input;

  const kinect_vo_msgs::VoStatusPtr status = boost::make_shared<kinect_vo_msgs::VoStatus>();
  convert::toMsg(frame.result, *status);
  status->header.stamp = msg.header.stamp;
  status->header.frame_id = fixed_frame_;
  status->segment = frame.segment;
  status->frame_index = msg.frame_index;
  if (frame.estimated) status->landmarks = static_cast<uint32_t>(frame.landmarks);
  status->frames_processed = frame.frames_processed;
  status->dropped_frames = gaps_ + upstream_dropped_;
  status_pub_.publish(status);
  last_status_ = *status;
}

void PoseEstimatorNodelet::publish(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame) {
  const ros::Time stamp = msg.header.stamp;
  publishStatus(msg, frame);
  if (!frame.finite) {
    NODELET_ERROR_THROTTLE(5.0, "non-finite pose at %.3f: not published", stamp.toSec());
    return;
  }
  if (publish_tf_) {
    if (publish_map_to_odom_) {
      publishMapToOdom(stamp, frame.fixed_T_base);
    } else {
      geometry_msgs::TransformStamped t = tf2::eigenToTransform(frame.fixed_T_base);
      t.header.stamp = stamp;
      t.header.frame_id = odom_frame_;
      t.child_frame_id = base_frame_;
      tf_broadcaster_->sendTransform(t);
    }
  }

  const nav_msgs::OdometryPtr odom = boost::make_shared<nav_msgs::Odometry>();
  odom->header.stamp = stamp;
  odom->header.frame_id = fixed_frame_;
  odom->child_frame_id = base_frame_;
  convert::toMsg(frame.fixed_T_base, odom->pose.pose);
  odom->twist.twist.linear.x = frame.linear_velocity.x();
  odom->twist.twist.linear.y = frame.linear_velocity.y();
  odom->twist.twist.linear.z = frame.linear_velocity.z();
  odom->twist.twist.angular.x = frame.angular_velocity.x();
  odom->twist.twist.angular.y = frame.angular_velocity.y();
  odom->twist.twist.angular.z = frame.angular_velocity.z();
  for (int i = 0; i < 6; ++i) {
    odom->pose.covariance[i * 7] = frame.pose_variance[i];
    odom->twist.covariance[i * 7] = frame.twist_variance[i];
  }
  odom_pub_.publish(odom);
  diagnostics_.tick(stamp);

  if (frame.result.tracked()) {
    const geometry_msgs::PoseStampedPtr camera_pose = boost::make_shared<geometry_msgs::PoseStamped>();
    camera_pose->header.stamp = stamp;
    camera_pose->header.frame_id = fixed_frame_;
    convert::toMsg(frame.fixed_T_camera, camera_pose->pose);
    camera_pose_pub_.publish(camera_pose);

    geometry_msgs::PoseStamped base_pose;
    base_pose.header = camera_pose->header;
    base_pose.pose = odom->pose.pose;
    path_.push_back(base_pose);
    while (static_cast<int>(path_.size()) > std::max(1, path_max_poses_)) path_.pop_front();
  }
  if (path_pub_.getNumSubscribers() > 0 && (last_path_pub_.isZero() || (stamp - last_path_pub_).toSec() >= path_period_)) {
    const nav_msgs::PathPtr path = boost::make_shared<nav_msgs::Path>();
    path->header.stamp = stamp;
    path->header.frame_id = fixed_frame_;
    path->poses.assign(path_.begin(), path_.end());
    path_pub_.publish(path);
    last_path_pub_ = stamp;
  }
  if (landmarks_pub_.getNumSubscribers() > 0 &&
      (last_landmarks_pub_.isZero() || (stamp - last_landmarks_pub_).toSec() >= landmarks_period_)) {
    const sensor_msgs::PointCloud2Ptr cloud = boost::make_shared<sensor_msgs::PointCloud2>();
    cloud->header.stamp = stamp;
    cloud->header.frame_id = fixed_frame_;
    convert::landmarksToMsg(tracker_->map(), tracker_->anchor(), *cloud);
    landmarks_pub_.publish(cloud);
    last_landmarks_pub_ = stamp;
  }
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
  const std::string error =
      lookUp(*tf_buffer_, odom_frame_, base_frame_, at_stamp ? stamp : ros::Time(0), odom_base, refused);
  if (!error.empty()) {
    NODELET_WARN_THROTTLE(5.0, refused ? "%s -> %s refused (%s): map -> odom not published"
                                       : "no %s -> %s (%s): map -> odom not published",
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
  res.message = res.success ? "wrote " + std::to_string(tracker_->trajectory().size()) + " poses to " + path
                            : "save_trajectory refused '" + octomap_sink::withoutControlCharacters(req.path) + "': " + error;
  if (!res.success) NODELET_WARN("%s", res.message.c_str());
  else NODELET_INFO("save_trajectory: %s", res.message.c_str());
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
  res.message = res.success ? "wrote " + std::to_string(saved.size()) + " landmarks to " + path + " and " +
                                  descriptor_path
                            : "save_landmarks refused '" + octomap_sink::withoutControlCharacters(req.path) + "': " + error;
  if (!res.success) NODELET_WARN("%s", res.message.c_str());
  else NODELET_INFO("save_landmarks: %s", res.message.c_str());
  return true;
}

void PoseEstimatorNodelet::reconfigure(PoseEstimatorConfig& values, uint32_t /*level*/) {
  VoConfig next = config_;
  next.matching.max_distance = values.max_distance;
  next.ransac.inlier_threshold = values.inlier_threshold;
  next.ransac.min_iterations = values.min_iterations;
  next.ransac.max_iterations = values.max_iterations;
  next.ransac.min_inliers = values.min_inliers;
  next.gate.enabled = values.gate_enabled;
  next.gate.translation = values.gate_translation;
  next.gate.rotation_deg = values.gate_rotation_deg;
  const std::string invalid = next.validate();
  if (!invalid.empty() || next.ransac.min_iterations > next.ransac.max_iterations) {
    NODELET_WARN("reconfigure refused (%s): keeping the current settings",
                 invalid.empty() ? "min_iterations > max_iterations" : invalid.c_str());
    values.min_iterations = config_.ransac.min_iterations;
    values.max_iterations = config_.ransac.max_iterations;
    return;
  }
  if (toYaml(next) == toYaml(config_)) return;
  config_ = next;
  NODELET_INFO("reconfigured: Hamming <= %d bits, RANSAC %.3f m %d..%d iterations >= %d inliers, gate %s %.4f m %.2f deg",
               config_.effectiveMaxDistance(), config_.ransac.inlier_threshold, config_.ransac.min_iterations,
               config_.ransac.max_iterations, config_.ransac.min_inliers, config_.gate.enabled ? "on" : "off",
               config_.gate.translation, config_.gate.rotation_deg);
  tracker_->reconfigure(config_);  // continues from the current pose in a new segment once the run has started
}

void PoseEstimatorNodelet::checkInput(const ros::WallTimerEvent&) {
  const double silent = (ros::WallTime::now() - last_frame_wall_).toSec();
  if (silent >= 5.0)
    NODELET_WARN("no feature frames on %s for %.0f s (is kinect_vo/FeatureFrontend running and getting images?)",
                 frame_sub_.getTopic().c_str(), silent);
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::PoseEstimatorNodelet, nodelet::Nodelet)
