// kinect_vo/PoseEstimator: vo/feature_frame -> the core tracker (pose estimator, segments, anchor, restarts,
// relocalisation, twist and covariance, trajectory record, the back-end; see kinect_vo/tracker.h) -> TF,
// vo/odometry, vo/path, vo/status, vo/landmarks, vo/camera_pose and, with the back-end, vo/keyframe_graph and
// vo/loop_markers; services to reset and to save the trajectory and the landmark map.
// This file wires parameters, frames and messages; pose_estimator_services.cpp the TF lookups (the mount
// base_frame -> camera frame, the base's odometry for the motion prior and for map -> odom), the back-end's
// outputs and the services.
//
// Poses: fixed_T_camera = anchor * world_T_camera (tracker.h). A clean start anchors at the URDF's
// base_footprint -> camera transform from TF (the mount), so the base starts at the fixed frame's origin. Without
// that transform after mount_timeout the tracker's fallback mount is used (planarMountFromParams of the planar/
// parameters: a level camera at planar/camera_height), the same one kinect_vo_offline uses without --urdf.
//
// The back-end (REP-105: map -> odom carries the correction, odom stays continuous). Handheld, the raw VO goes
// out as odom -> base_frame as before and map -> odom is the correction map_T_fixed. With a base (publish_map_to_odom)
// the fixed frame is map itself: map -> odom = corrected map_T_base * odom_T_base(wheels)^-1, and vo/odometry and
// vo/landmarks (in map) are corrected too, so they agree with TF. vo/path is the corrected path in map_frame either
// way. vo/camera_pose stays the raw VO in the fixed frame: the map server inserts it through vo/keyframe_graph's
// correction (octomap_sink/keyframe_map.h), as it rebuilds from the graph's keyframes.

#include "pose_estimator_nodelet.h"

#include <cstdlib>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/package.h>
#include <tf2_eigen/tf2_eigen.h>

#include <octomap_sink/safe_files.h>

namespace kinect_vo {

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
  path_ = CorrectedPath(static_cast<std::size_t>(std::max(1, path_max_poses_)));
  pnh.param("loop_markers/publish_rate", loop_markers_rate_, loop_markers_rate_);
  pnh.param("backend/inline", run.backend_inline, run.backend_inline);
  // The shipped vocabulary, for a configuration that names none (backend/vocabulary_file "").
  const std::string package = ros::package::getPath("kinect_vo");
  if (!package.empty()) run.default_vocabulary_file = package + "/config/loop_vocabulary.voc";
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
    if (severity == Tracker::Severity::kInfo)
      NODELET_INFO("%s", text.c_str());
    else if (severity == Tracker::Severity::kWarning)
      NODELET_WARN("%s", text.c_str());
    else
      NODELET_ERROR("%s", text.c_str());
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
    const bool bad =
        status.state == kinect_vo_msgs::VoStatus::LOST || status.state == kinect_vo_msgs::VoStatus::REJECTED;
    s.summary(bad ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK,
              status.state_name.empty() ? "no frame yet"
                                        : status.state_name + (status.reason.empty() ? "" : ": " + status.reason));
    s.add("segment", status.segment);
    s.add("frames processed", status.frames_processed);
    s.add("frames dropped", status.dropped_frames);
    s.add("landmarks", status.landmarks);
  });
  startBackendOutputs(nh);  // after the diagnostics' start: it adds a task of its own
  reconfigure_server_.reset(new dynamic_reconfigure::Server<PoseEstimatorConfig>(reconfigure_mutex_, pnh));
  PoseEstimatorConfig initial = PoseEstimatorConfig::__getDefault__();
  toReconfigure(config_, initial);  // the start values are the parameters', not the .cfg's defaults
  reconfigure_server_->updateConfig(initial);
  reconfigure_server_->setCallback(
      boost::bind(&PoseEstimatorNodelet::reconfigure, this, boost::placeholders::_1, boost::placeholders::_2));

  // Queue 1: a frame that arrives while the previous one is processed replaces the waiting one (a gap in
  // frame_index, counted as dropped).
  frame_sub_ = nh.subscribe("vo/feature_frame", 1, &PoseEstimatorNodelet::frameCallback, this);
  mount_wait_start_ = last_frame_wall_ = ros::WallTime::now();
  input_watchdog_ = nh.createWallTimer(ros::WallDuration(5.0), &PoseEstimatorNodelet::checkInput, this);

  NODELET_INFO("subscribes %s; publishes %s, %s, %s, %s, %s%s; services %s, %s, %s", frame_sub_.getTopic().c_str(),
               odom_pub_.getTopic().c_str(), path_pub_.getTopic().c_str(), status_pub_.getTopic().c_str(),
               landmarks_pub_.getTopic().c_str(), camera_pose_pub_.getTopic().c_str(),
               debug_addresses_ ? (", " + address_pub_.getTopic()).c_str() : "", reset_srv_.getService().c_str(),
               save_trajectory_srv_.getService().c_str(), save_landmarks_srv_.getService().c_str());
  NODELET_INFO("saves only inside output_directory %s; keeps at most %d trajectory poses", output_directory_.c_str(),
               tracker_->params().trajectory_max_poses);
  NODELET_INFO(
      "TF: %s %s -> %s (camera mount from %s -> <camera frame>, %.1f s timeout); fixed frame %s; "
      "covariance tracked %g m^2 / %g rad^2, lost %g; landmarks %.1f Hz (%s PCD), path %.1f Hz max %d poses%s%s",
      publish_tf_ ? "publishes" : "does not publish", publish_map_to_odom_ ? map_frame_.c_str() : odom_frame_.c_str(),
      publish_map_to_odom_ ? odom_frame_.c_str() : base_frame_.c_str(), base_frame_.c_str(), mount_timeout_,
      fixed_frame_.c_str(), run.position_variance, run.orientation_variance, run.lost_variance, landmarks_rate,
      pcd_binary_ ? "binary" : "ascii", path_rate, path_max_poses_,
      run.landmark_map_file.empty() ? "" : "; landmark map ", run.landmark_map_file.c_str());
  NODELET_INFO(
      "estimator configuration '%s': Hamming <= %d bits, RANSAC base %d, %.3f m, %d..%d iterations, "
      ">= %d inliers, local model %d poses stride %d, static gate %s %.4f m %.2f deg",
      config_.name.c_str(), config_.effectiveMaxDistance(), config_.ransac.base_size, config_.ransac.inlier_threshold,
      config_.ransac.min_iterations, config_.ransac.max_iterations, config_.ransac.min_inliers,
      config_.local_model.frames, config_.local_model.stride, config_.gate.enabled ? "on" : "off",
      config_.gate.translation, config_.gate.rotation_deg);
  NODELET_INFO("planar mode %s; base motion prior %s", config_.planar.enabled ? "on" : "off",
               base_motion_prior_ && publish_map_to_odom_ ? "on (odom -> base_frame from the base)"
                                                          : "off (needs publish_map_to_odom)");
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
  // odom -> base_frame; without one that transform is our own output).
  Eigen::Isometry3d odom_T_base;
  const bool have_odom = base_motion_prior_ && publish_map_to_odom_ && baseOdometry(stamp, odom_T_base);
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
  status->keyframe = frame.keyframe;
  status->keyframe_id = frame.keyframe_id;
  if (const Backend* backend = tracker_->backend()) convert::toMsg(backend->status(), *status);
  status_pub_.publish(status);
  last_status_ = *status;
}

void PoseEstimatorNodelet::publish(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame) {
  const ros::Time stamp = msg.header.stamp;
  publishStatus(msg, frame);
  const bool corrected = tracker_->backend() != nullptr;
  const Eigen::Isometry3d map_T_fixed = corrected ? frame.map_T_fixed : Eigen::Isometry3d::Identity();
  if (!frame.finite || !map_T_fixed.matrix().allFinite()) {
    NODELET_ERROR_THROTTLE(5.0, "non-finite %s at %.3f: not published", frame.finite ? "correction" : "pose",
                           stamp.toSec());
    return;
  }
  last_stamp_ = stamp;
  // With a base the fixed frame is map_frame: what goes out in it is corrected (see the top of the file).
  const Eigen::Isometry3d in_fixed = corrected && publish_map_to_odom_ ? map_T_fixed : Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d fixed_T_base = in_fixed * frame.fixed_T_base;
  if (publish_tf_) {
    if (publish_map_to_odom_) {
      publishMapToOdom(stamp, fixed_T_base);
    } else {
      std::vector<geometry_msgs::TransformStamped> transforms(1, tf2::eigenToTransform(frame.fixed_T_base));
      transforms[0].header.frame_id = odom_frame_;
      transforms[0].child_frame_id = base_frame_;
      if (corrected) {
        transforms.push_back(tf2::eigenToTransform(map_T_fixed));
        transforms[1].header.frame_id = map_frame_;
        transforms[1].child_frame_id = odom_frame_;
      }
      for (auto& t : transforms) t.header.stamp = stamp;
      tf_broadcaster_->sendTransform(transforms);
    }
  }

  const nav_msgs::OdometryPtr odom = boost::make_shared<nav_msgs::Odometry>();
  odom->header.stamp = stamp;
  odom->header.frame_id = fixed_frame_;
  odom->child_frame_id = base_frame_;
  convert::toMsg(fixed_T_base, odom->pose.pose);
  tf2::toMsg(frame.linear_velocity, odom->twist.twist.linear);  // zero without a twist
  tf2::toMsg(frame.angular_velocity, odom->twist.twist.angular);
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
    convert::toMsg(frame.fixed_T_camera, camera_pose->pose);  // raw: the map server applies the graph's correction
    camera_pose_pub_.publish(camera_pose);
    path_.add(stamp.toSec(), frame.keyframe_id, frame.fixed_T_base, map_T_fixed);
  }
  if (corrected) updateBackendOutputs();
  if (path_changed_) last_path_pub_ = ros::Time();  // a new correction shows at once
  if (path_pub_.getNumSubscribers() > 0 &&
      (last_path_pub_.isZero() || (stamp - last_path_pub_).toSec() >= path_period_))
    publishPath(stamp);
  if (landmarks_pub_.getNumSubscribers() > 0 &&
      (last_landmarks_pub_.isZero() || (stamp - last_landmarks_pub_).toSec() >= landmarks_period_)) {
    const sensor_msgs::PointCloud2Ptr cloud = boost::make_shared<sensor_msgs::PointCloud2>();
    cloud->header.stamp = stamp;
    cloud->header.frame_id = fixed_frame_;
    convert::landmarksToMsg(tracker_->map(), in_fixed * tracker_->anchor(), *cloud);
    landmarks_pub_.publish(cloud);
    last_landmarks_pub_ = stamp;
  }
}

void PoseEstimatorNodelet::checkInput(const ros::WallTimerEvent&) {
  const double silent = (ros::WallTime::now() - last_frame_wall_).toSec();
  if (silent >= 5.0)
    NODELET_WARN("no feature frames on %s for %.0f s (is kinect_vo/FeatureFrontend running and getting images?)",
                 frame_sub_.getTopic().c_str(), silent);
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::PoseEstimatorNodelet, nodelet::Nodelet)
