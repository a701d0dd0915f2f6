// kinect_vo/PoseEstimator: vo/feature_frame -> the core pose estimator (local model, matching, RANSAC, gating,
// landmark map) -> TF, vo/odometry, vo/path, vo/status, vo/landmarks, vo/camera_pose; services to reset and to
// save the trajectory and the landmark map.
//
// Poses: the core gives world_T_camera, the camera optical frame in the segment's first camera frame. A segment's
// anchor places that frame in the fixed frame (odom, or map with publish_map_to_odom): fixed_T_camera =
// anchor * world_T_camera. A clean start anchors at the URDF's base_footprint -> camera transform (the mount),
// so the base starts at the fixed frame's origin and the first camera pose sits where the URDF puts the camera.

#include <cstdlib>
#include <deque>
#include <memory>
#include <sstream>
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
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/ros/vo_params.h"

namespace kinect_vo {

class PoseEstimatorNodelet : public nodelet::Nodelet {
 private:
  // Compact (64 bytes): the record grows by one entry per published pose until trajectory/max_poses.
  struct TrajectoryEntry {
    double stamp;                    // [s]
    Eigen::Vector3d position;        // [m] camera in the fixed frame
    Eigen::Quaterniond orientation;  // camera in the fixed frame
  };

  void onInit() override;
  void frameCallback(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  void handleFrame(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  void publishRejected(const kinect_vo_msgs::FeatureFrame& msg, const std::string& reason);
  // Resolves `requested` inside output_directory (created if missing); the reason when it cannot.
  std::string outputPath(const std::string& requested, std::string& resolved) const;
  // False while the mount is unknown or invalid; `why` then says what is missing.
  bool resolveMount(const std::string& camera_frame, std::string& why);
  void restart(bool keep_pose, const std::string& why);
  void loadLandmarkMap(const CameraModel& camera);
  void publish(const kinect_vo_msgs::FeatureFrame& msg, const FrameResult& result);
  void publishMapToOdom(const ros::Time& stamp, const Eigen::Isometry3d& map_T_base);
  void fillCovariance(const FrameResult& result, nav_msgs::Odometry& odom) const;
  bool resetService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool saveTrajectoryService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  bool saveLandmarksService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  void reconfigure(PoseEstimatorConfig& values, uint32_t level);
  void checkInput(const ros::WallTimerEvent&);
  // The camera's motion since the previous frame from the base's odom -> base_frame (through the mount), for the
  // estimator's guess on frames without a measurement. False when there is no such transform yet.
  bool baseMotionPrior(const ros::Time& stamp, Eigen::Isometry3d& previous_camera_T_camera);

  // Parameters (fixed after onInit).
  std::string odom_frame_ = "odom", map_frame_ = "map", base_frame_ = "base_footprint", fixed_frame_;
  bool publish_tf_ = true, publish_map_to_odom_ = false;
  double mount_timeout_ = 5.0;            // [s] wall
  double odom_wait_ = 0.1;                // [s] wall
  double position_variance_ = 1e-4;       // [m^2]
  double orientation_variance_ = 1e-4;    // [rad^2]
  double lost_variance_ = 1e6;            // [m^2] and [rad^2]
  double recovered_factor_ = 100.0;       // [-]
  double landmarks_period_ = 1.0;         // [s]
  double path_period_ = 0.5;              // [s]
  int path_max_poses_ = 10000;            // [-]
  int trajectory_max_poses_ = 1000000;    // [-] poses kept for save_trajectory (64 bytes each)
  std::string output_directory_;          // save_trajectory / save_landmarks write only inside it
  std::string landmark_map_file_;
  int relocalise_max_frames_ = 90;        // [-]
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
  std::unique_ptr<PoseEstimator> estimator_;
  FrameFeatures features_;
  Eigen::Isometry3d anchor_ = Eigen::Isometry3d::Identity();  // fixed_T_world of the segment
  bool anchor_at_mount_ = true;   // a clean start: the anchor is the mount, once it is known
  Eigen::Isometry3d mount_ = Eigen::Isometry3d::Identity();   // base_T_camera from the URDF
  std::string mount_camera_frame_;
  bool have_mount_ = false;
  ros::WallTime mount_wait_start_;
  uint32_t segment_ = 0;
  std::deque<TrajectoryEntry> trajectory_;
  uint64_t trajectory_dropped_ = 0;  // oldest poses dropped at trajectory/max_poses in this segment
  std::deque<geometry_msgs::PoseStamped> path_;
  bool have_last_ = false;
  ros::Time last_stamp_, last_landmarks_pub_, last_path_pub_;
  uint32_t last_index_ = 0;
  uint32_t gaps_ = 0;               // frames missing between the front-end and us [-]
  uint32_t upstream_dropped_ = 0;   // the front-end's own count [-]
  uint32_t processed_ = 0;
  bool have_previous_base_ = false; // for the twist
  Eigen::Isometry3d previous_base_ = Eigen::Isometry3d::Identity();
  ros::Time previous_base_stamp_;
  bool landmark_map_tried_ = false, relocalising_ = false;
  int relocalise_attempts_ = 0;
  bool have_odom_base_ = false;     // odom -> base_frame at the previous frame, for the motion prior
  Eigen::Isometry3d odom_base_ = Eigen::Isometry3d::Identity();
  bool prior_announced_ = false;
  kinect_vo_msgs::VoStatus last_status_;
  ros::WallTime last_frame_wall_;
};

void PoseEstimatorNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  auto frame_param = [&](const char* name, std::string& value) {
    pnh.param(name, value, value);
    while (!value.empty() && value[0] == '/') value.erase(0, 1);  // frame ids never start with '/'
  };
  frame_param("odom_frame", odom_frame_);
  frame_param("map_frame", map_frame_);
  frame_param("base_frame", base_frame_);
  pnh.param("publish_tf", publish_tf_, publish_tf_);
  pnh.param("publish_map_to_odom", publish_map_to_odom_, publish_map_to_odom_);
  fixed_frame_ = publish_map_to_odom_ ? map_frame_ : odom_frame_;
  pnh.param("mount_timeout", mount_timeout_, mount_timeout_);
  pnh.param("odom_wait", odom_wait_, odom_wait_);
  pnh.param("covariance/position", position_variance_, position_variance_);
  pnh.param("covariance/orientation", orientation_variance_, orientation_variance_);
  pnh.param("covariance/lost", lost_variance_, lost_variance_);
  pnh.param("covariance/recovered_factor", recovered_factor_, recovered_factor_);
  double landmarks_rate = 1.0, path_rate = 2.0;
  pnh.param("landmarks/publish_rate", landmarks_rate, landmarks_rate);
  pnh.param("landmarks/pcd_binary", pcd_binary_, pcd_binary_);
  pnh.param("path/publish_rate", path_rate, path_rate);
  pnh.param("path/max_poses", path_max_poses_, path_max_poses_);
  pnh.param("trajectory/max_poses", trajectory_max_poses_, trajectory_max_poses_);
  if (trajectory_max_poses_ < 1) {
    NODELET_WARN("trajectory/max_poses %d is not positive: using 1000000", trajectory_max_poses_);
    trajectory_max_poses_ = 1000000;
  }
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
  pnh.param("landmark_map_file", landmark_map_file_, std::string());
  pnh.param("landmark_map/relocalise_frames", relocalise_max_frames_, relocalise_max_frames_);
  pnh.param("debug/publish_addresses", debug_addresses_, false);
  pnh.param("base_motion_prior", base_motion_prior_, base_motion_prior_);
  double min_rate = 5.0, max_rate = 60.0, max_delay = 1.0;
  pnh.param("diagnostics/min_rate", min_rate, min_rate);
  pnh.param("diagnostics/max_rate", max_rate, max_rate);
  pnh.param("diagnostics/max_delay", max_delay, max_delay);
  if (publish_map_to_odom_ && !publish_tf_)
    NODELET_WARN("publish_map_to_odom is set but publish_tf is false: no map -> odom transform will be published");
  if (!(lost_variance_ > position_variance_ && lost_variance_ > orientation_variance_))
    NODELET_WARN("covariance/lost (%g) should be far larger than the tracked variances", lost_variance_);

  const std::string error = readVoConfig(pnh, config_);
  if (!error.empty()) NODELET_ERROR("%s: using the default configuration", error.c_str());
  estimator_.reset(new PoseEstimator(config_));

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
  PoseEstimatorConfig initial = PoseEstimatorConfig::__getDefault__();
  toReconfigure(config_, initial);  // the start values are the parameters', not the .cfg's defaults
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
               output_directory_.c_str(), trajectory_max_poses_);
  NODELET_INFO("TF: %s %s -> %s (camera mount from %s -> <camera frame>, %.1f s timeout); fixed frame %s; "
               "covariance tracked %g m^2 / %g rad^2, lost %g; landmarks %.1f Hz (%s PCD), path %.1f Hz max %d poses%s%s",
               publish_tf_ ? "publishes" : "does not publish",
               publish_map_to_odom_ ? map_frame_.c_str() : odom_frame_.c_str(),
               publish_map_to_odom_ ? odom_frame_.c_str() : base_frame_.c_str(), base_frame_.c_str(), mount_timeout_,
               fixed_frame_.c_str(), position_variance_, orientation_variance_, lost_variance_, landmarks_rate,
               pcd_binary_ ? "binary" : "ascii", path_rate, path_max_poses_,
               landmark_map_file_.empty() ? "" : "; landmark map ", landmark_map_file_.c_str());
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
  if (have_mount_ && camera_frame == mount_camera_frame_) return true;
  why = "waiting for the transform " + base_frame_ + " -> " + camera_frame;
  std::string error;
  if (tf_buffer_->canTransform(base_frame_, camera_frame, ros::Time(0), &error)) {
    try {
      Eigen::Isometry3d mount;
      const std::string invalid =
          convert::fromMsg(tf_buffer_->lookupTransform(base_frame_, camera_frame, ros::Time(0)).transform, mount);
      if (!invalid.empty()) {
        // A broken URDF or a rogue TF publisher: never fall back silently, keep refusing until it is fixed.
        why = "the camera mount " + base_frame_ + " -> " + camera_frame + " from TF is refused: " + invalid;
        NODELET_ERROR_THROTTLE(5.0, "%s", why.c_str());
        return false;
      }
      mount_ = mount;
      have_mount_ = true;
      mount_camera_frame_ = camera_frame;
      const Eigen::Vector3d t = mount_.translation();
      NODELET_INFO("camera mount %s -> %s: (%.4f, %.4f, %.4f) m", base_frame_.c_str(), camera_frame.c_str(), t.x(),
                   t.y(), t.z());
      return true;
    } catch (const tf2::TransformException& ex) {
      error = ex.what();
    }
  }
  if ((ros::WallTime::now() - mount_wait_start_).toSec() < mount_timeout_) {
    NODELET_WARN_THROTTLE(2.0, "waiting for the transform %s -> %s (is robot_state_publisher running?)",
                          base_frame_.c_str(), camera_frame.c_str());
    return false;
  }
  NODELET_WARN("no transform %s -> %s after %.1f s: treating the camera optical frame as %s (poses stay "
               "consistent, but the base is not where the robot is)",
               base_frame_.c_str(), camera_frame.c_str(), mount_timeout_, base_frame_.c_str());
  mount_.setIdentity();
  have_mount_ = true;
  mount_camera_frame_ = camera_frame;
  return true;
}

void PoseEstimatorNodelet::restart(bool keep_pose, const std::string& why) {
  if (keep_pose) {
    // The new segment's world frame is the camera's current pose, so the published pose does not jump.
    anchor_ = anchor_ * estimator_->pose();
    anchor_at_mount_ = false;
  } else {
    anchor_at_mount_ = true;
    if (have_mount_) anchor_ = mount_;
    trajectory_.clear();
    trajectory_dropped_ = 0;
    path_.clear();
    have_previous_base_ = false;
  }
  relocalising_ = false;
  have_odom_base_ = false;
  estimator_.reset(new PoseEstimator(config_));
  ++segment_;
  NODELET_WARN("%s: new trajectory segment %u%s", why.c_str(), segment_,
               keep_pose ? " continuing from the current pose (the landmark map starts over)" : " at the origin");
}

void PoseEstimatorNodelet::loadLandmarkMap(const CameraModel& camera) {
  landmark_map_tried_ = true;
  SavedLandmarks saved;
  const std::string error = loadLandmarks(landmark_map_file_, saved);
  if (!error.empty()) {
    NODELET_ERROR("cannot load the landmark map: %s; starting without it", error.c_str());
    return;
  }
  FrameFeatures seed;
  seedFrameFromLandmarks(saved, camera, 0.0, seed);
  const FrameResult r = estimator_->estimate(seed);
  if (r.state != TrackingState::kTracking) {
    NODELET_ERROR("the landmark map %s (%zu landmarks) cannot seed the estimator (%s): starting without it",
                  landmark_map_file_.c_str(), saved.size(), r.reason.c_str());
    estimator_.reset(new PoseEstimator(config_));
    return;
  }
  // The loaded landmarks are in the fixed frame, and they are now the estimator's world.
  anchor_.setIdentity();
  anchor_at_mount_ = false;
  relocalising_ = true;
  relocalise_attempts_ = 0;
  NODELET_INFO("loaded %zu landmarks from %s: localising in that map", saved.size(), landmark_map_file_.c_str());
}

void PoseEstimatorNodelet::frameCallback(const kinect_vo_msgs::FeatureFrameConstPtr& msg) {
  // The callback thread is the manager's: nothing may escape it.
  try {
    handleFrame(msg);
  } catch (...) {
    const std::string what = describeCurrentException();
    NODELET_ERROR_THROTTLE(5.0, "frame at %.3f failed: %s", msg->header.stamp.toSec(), what.c_str());
    try {
      restart(false, "failure while handling a frame");
      publishRejected(*msg, "pose estimator failed: " + what);
    } catch (...) {
      NODELET_ERROR_THROTTLE(5.0, "cannot even report the failure: %s", describeCurrentException().c_str());
    }
  }
}

void PoseEstimatorNodelet::publishRejected(const kinect_vo_msgs::FeatureFrame& msg, const std::string& reason) {
  FrameResult result;
  result.state = TrackingState::kRejected;
  result.reason = reason;
  result.world_T_camera = estimator_->pose();
  kinect_vo_msgs::VoStatus status;
  convert::toMsg(result, status);
  status.header.stamp = msg.header.stamp;
  status.header.frame_id = fixed_frame_;
  status.segment = segment_;
  status.frame_index = msg.frame_index;
  status.frames_processed = processed_;
  status.dropped_frames = gaps_ + upstream_dropped_;
  status_pub_.publish(status);
  last_status_ = status;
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
  if (have_last_ && stamp < last_stamp_) {
    std::ostringstream why;
    why << "stamps went back by " << (last_stamp_ - stamp).toSec() << " s (bag loop or restarted clock)";
    restart(false, why.str());
    last_landmarks_pub_ = last_path_pub_ = ros::Time();
  }
  if (have_last_ && msg->frame_index > last_index_ + 1) gaps_ += msg->frame_index - last_index_ - 1;
  have_last_ = true;
  last_stamp_ = stamp;
  last_index_ = msg->frame_index;
  upstream_dropped_ = msg->dropped_input;

  std::string camera_frame = msg->header.frame_id;
  while (!camera_frame.empty() && camera_frame[0] == '/') camera_frame.erase(0, 1);
  FrameResult result;
  std::string no_mount;
  if (!resolveMount(camera_frame, no_mount)) {
    publishRejected(*msg, no_mount);
    return;
  }
  if (anchor_at_mount_) anchor_ = mount_;

  const std::string invalid = convert::fromMsg(*msg, features_);
  if (!invalid.empty()) {
    features_ = FrameFeatures();
    features_.stamp = stamp.toSec();
    features_.problem = invalid;
    features_.rejected = true;
  }
  if (!landmark_map_tried_ && !landmark_map_file_.empty() && invalid.empty()) loadLandmarkMap(features_.camera);
  if (!features_.problem.empty())
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f %s: %s", stamp.toSec(), features_.rejected ? "rejected" : "unusable",
                          features_.problem.c_str());

  // The base's odometry is the motion guess while the camera cannot measure (only with a base that owns
  // odom -> base_frame; without one that transform is our own output).
  Eigen::Isometry3d prior;
  const bool have_prior = base_motion_prior_ && publish_map_to_odom_ && baseMotionPrior(stamp, prior);
  // Planar mode: the floor is the fixed frame's z = 0 plane, the mount is the URDF's.
  estimator_->setPlanarFrames(anchor_, mount_);
  try {
    result = estimator_->estimate(features_, have_prior ? &prior : nullptr);
  } catch (...) {
    // Never expected (the core reports bad input as REJECTED); a clean restart beats killing the manager.
    const std::string what = describeCurrentException();
    NODELET_ERROR_THROTTLE(5.0, "estimator failed on the frame at %.3f: %s", stamp.toSec(), what.c_str());
    restart(false, "estimator failure");
    result = FrameResult();
    result.state = TrackingState::kRejected;
    result.reason = "estimator failed: " + what;
    result.world_T_camera = estimator_->pose();
  }
  ++processed_;
  if (relocalising_) {
    if (result.tracked()) {
      relocalising_ = false;
      const Eigen::Vector3d t = result.world_T_camera.translation();
      NODELET_INFO("localised in the loaded landmark map: camera at (%.3f, %.3f, %.3f) m in %s", t.x(), t.y(), t.z(),
                   fixed_frame_.c_str());
    } else if (++relocalise_attempts_ >= relocalise_max_frames_) {
      restart(false, "no match with the loaded landmark map in " + std::to_string(relocalise_attempts_) + " frames");
      result.world_T_camera = estimator_->pose();
    }
  }
  if (result.state == TrackingState::kLost)
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f LOST: %s", stamp.toSec(), result.reason.c_str());
  publish(*msg, result);
}

bool PoseEstimatorNodelet::baseMotionPrior(const ros::Time& stamp, Eigen::Isometry3d& previous_camera_T_camera) {
  Eigen::Isometry3d odom_base;
  try {
    // The base's odometry of this stamp may not have arrived yet: then its newest is the best guess.
    const ros::Time when = tf_buffer_->canTransform(odom_frame_, base_frame_, stamp) ? stamp : ros::Time(0);
    const std::string invalid =
        convert::fromMsg(tf_buffer_->lookupTransform(odom_frame_, base_frame_, when).transform, odom_base);
    if (!invalid.empty()) {
      NODELET_WARN_THROTTLE(5.0, "%s -> %s refused for the motion prior: %s", odom_frame_.c_str(),
                            base_frame_.c_str(), invalid.c_str());
      return false;
    }
  } catch (const tf2::TransformException& ex) {
    NODELET_DEBUG_THROTTLE(5.0, "no %s -> %s for the motion prior: %s", odom_frame_.c_str(), base_frame_.c_str(),
                           ex.what());
    return false;
  }
  const bool had = have_odom_base_;
  const Eigen::Isometry3d previous = odom_base_;
  odom_base_ = odom_base;
  have_odom_base_ = true;
  if (!had) return false;
  if (!prior_announced_) {
    prior_announced_ = true;
    NODELET_INFO("using %s -> %s as the motion guess on frames the camera cannot measure", odom_frame_.c_str(),
                 base_frame_.c_str());
  }
  previous_camera_T_camera = mount_.inverse() * (previous.inverse() * odom_base) * mount_;
  return true;
}

void PoseEstimatorNodelet::fillCovariance(const FrameResult& result, nav_msgs::Odometry& odom) const {
  double position = lost_variance_, orientation = lost_variance_;
  if (result.tracked() && estimator_->initialised()) {
    const double factor = result.state == TrackingState::kRecovered ? recovered_factor_ : 1.0;
    position = position_variance_ * factor;
    orientation = orientation_variance_ * factor;
  }
  for (int i = 0; i < 6; ++i) {
    const double v = i < 3 ? position : orientation;
    odom.pose.covariance[i * 7] = v;
    // Velocities come from two poses, so they are good only when the pose is.
    odom.twist.covariance[i * 7] = result.tracked() && have_previous_base_ ? 2.0 * v : lost_variance_;
  }
}

void PoseEstimatorNodelet::publish(const kinect_vo_msgs::FeatureFrame& msg, const FrameResult& result) {
  const ros::Time stamp = msg.header.stamp;
  const Eigen::Isometry3d fixed_T_camera = anchor_ * result.world_T_camera;
  const Eigen::Isometry3d fixed_T_base = fixed_T_camera * mount_.inverse();
  const bool finite = fixed_T_base.matrix().allFinite();
  if (!finite) NODELET_ERROR_THROTTLE(5.0, "non-finite pose at %.3f: not published", stamp.toSec());

  const kinect_vo_msgs::VoStatusPtr status = boost::make_shared<kinect_vo_msgs::VoStatus>();
  convert::toMsg(result, *status);
  status->header.stamp = stamp;
  status->header.frame_id = fixed_frame_;
  status->segment = segment_;
  status->frame_index = msg.frame_index;
  status->landmarks = static_cast<uint32_t>(estimator_->map().landmarkCount());
  status->frames_processed = processed_;
  status->dropped_frames = gaps_ + upstream_dropped_;
  status_pub_.publish(status);
  last_status_ = *status;
  if (!finite) return;

  trajectory_.push_back({stamp.toSec(), fixed_T_camera.translation(),
                         Eigen::Quaterniond(fixed_T_camera.linear()).normalized()});
  if (static_cast<int64_t>(trajectory_.size()) > trajectory_max_poses_) {
    if (trajectory_dropped_ == 0)
      NODELET_WARN("trajectory/max_poses %d reached: save_trajectory keeps only the newest poses from now on",
                   trajectory_max_poses_);
    trajectory_.pop_front();
    ++trajectory_dropped_;
  }

  if (publish_tf_) {
    if (publish_map_to_odom_) {
      publishMapToOdom(stamp, fixed_T_base);
    } else {
      geometry_msgs::TransformStamped t = tf2::eigenToTransform(fixed_T_base);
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
  convert::toMsg(fixed_T_base, odom->pose.pose);
  const double dt = (stamp - previous_base_stamp_).toSec();
  if (result.tracked() && have_previous_base_ && dt > 1e-6) {
    // Twist in the child frame (REP-105 / nav_msgs): the base's motion since the last tracked frame.
    const Eigen::Isometry3d delta = previous_base_.inverse() * fixed_T_base;
    const Eigen::AngleAxisd rotation(delta.linear());
    const Eigen::Vector3d v = delta.translation() / dt, w = rotation.axis() * rotation.angle() / dt;
    if (v.allFinite() && w.allFinite()) {
      odom->twist.twist.linear.x = v.x();
      odom->twist.twist.linear.y = v.y();
      odom->twist.twist.linear.z = v.z();
      odom->twist.twist.angular.x = w.x();
      odom->twist.twist.angular.y = w.y();
      odom->twist.twist.angular.z = w.z();
    }
  }
  fillCovariance(result, *odom);
  odom_pub_.publish(odom);
  diagnostics_.tick(stamp);
  if (result.tracked()) {
    have_previous_base_ = true;
    previous_base_ = fixed_T_base;
    previous_base_stamp_ = stamp;
  }

  if (result.tracked()) {
    const geometry_msgs::PoseStampedPtr camera_pose = boost::make_shared<geometry_msgs::PoseStamped>();
    camera_pose->header.stamp = stamp;
    camera_pose->header.frame_id = fixed_frame_;
    convert::toMsg(fixed_T_camera, camera_pose->pose);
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
    convert::landmarksToMsg(estimator_->map(), anchor_, *cloud);
    landmarks_pub_.publish(cloud);
    last_landmarks_pub_ = stamp;
  }
}

void PoseEstimatorNodelet::publishMapToOdom(const ros::Time& stamp, const Eigen::Isometry3d& map_T_base) {
  // The base owns odom -> base_footprint; map -> odom is what makes our estimate of the base hold.
  geometry_msgs::TransformStamped odom_T_base;
  // The base's odometry of this stamp may still be on its way through /tf: wait a little (wall time, so a stopped
  // sim clock cannot hang us), then fall back to the newest one.
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(odom_wait_);
  while (!tf_buffer_->canTransform(odom_frame_, base_frame_, stamp) && ros::WallTime::now() < give_up)
    ros::WallDuration(0.002).sleep();
  try {
    if (tf_buffer_->canTransform(odom_frame_, base_frame_, stamp)) {
      odom_T_base = tf_buffer_->lookupTransform(odom_frame_, base_frame_, stamp);
    } else {
      odom_T_base = tf_buffer_->lookupTransform(odom_frame_, base_frame_, ros::Time(0));
      NODELET_WARN_THROTTLE(5.0, "no %s -> %s at %.3f: using the latest one", odom_frame_.c_str(), base_frame_.c_str(),
                            stamp.toSec());
    }
  } catch (const tf2::TransformException& ex) {
    NODELET_WARN_THROTTLE(5.0, "no %s -> %s (%s): map -> odom not published", odom_frame_.c_str(), base_frame_.c_str(),
                          ex.what());
    return;
  }
  Eigen::Isometry3d odom_base;
  const std::string invalid = convert::fromMsg(odom_T_base.transform, odom_base);
  if (!invalid.empty()) {
    NODELET_WARN_THROTTLE(5.0, "%s -> %s refused (%s): map -> odom not published", odom_frame_.c_str(),
                          base_frame_.c_str(), invalid.c_str());
    return;
  }
  const Eigen::Isometry3d map_T_odom = map_T_base * odom_base.inverse();
  geometry_msgs::TransformStamped t = tf2::eigenToTransform(map_T_odom);
  t.header.stamp = stamp;
  t.header.frame_id = map_frame_;
  t.child_frame_id = odom_frame_;
  tf_broadcaster_->sendTransform(t);
}

bool PoseEstimatorNodelet::resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  restart(false, "reset requested");
  res.success = true;
  res.message = "reset: trajectory segment " + std::to_string(segment_) + " starts at the origin";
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
    // Frame ids come from outside (any peer can publish feature frames): no control character may reach the
    // file, where a newline would start a line of the sender's choosing.
    std::ostringstream out;
    out << "# kinect_vo trajectory: "
        << octomap_sink::withoutControlCharacters(mount_camera_frame_.empty() ? "camera optical frame" : mount_camera_frame_)
        << " in " << octomap_sink::withoutControlCharacters(fixed_frame_) << ", segment " << segment_;
    if (trajectory_dropped_ > 0) out << " (the oldest " << trajectory_dropped_ << " poses dropped at trajectory/max_poses)";
    out << ": t tx ty tz qx qy qz qw\n";
    out << std::fixed;
    for (const TrajectoryEntry& e : trajectory_) {
      const Eigen::Quaterniond& q = e.orientation;
      const Eigen::Vector3d& p = e.position;
      out.precision(6);
      out << e.stamp;
      out.precision(7);
      out << " " << p.x() << " " << p.y() << " " << p.z() << " " << q.x() << " " << q.y() << " " << q.z() << " "
          << q.w() << "\n";
    }
    error = octomap_sink::writeFileAtomically(path, out.str());
  } catch (...) {
    error = describeCurrentException();  // e.g. out of memory: the service answers, the manager lives
  }
  res.success = error.empty();
  res.message = res.success ? "wrote " + std::to_string(trajectory_.size()) + " poses to " + path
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
    collectLandmarks(estimator_->map(), anchor_, saved);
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
  const std::string refused = applyReconfigure(values, next);
  if (!refused.empty()) {
    NODELET_WARN("reconfigure refused (%s): keeping the current settings", refused.c_str());
    toReconfigure(config_, values);
    return;
  }
  const std::string changes = describeChanges(config_, next);
  if (changes.empty()) return;
  config_ = next;
  NODELET_INFO("reconfigured: %s", changes.c_str());
  // The core has no setters: a new estimator, anchored at the current pose (this runs between two frames).
  if (estimator_->initialised()) restart(true, "reconfigured");
  else estimator_.reset(new PoseEstimator(config_));
}

void PoseEstimatorNodelet::checkInput(const ros::WallTimerEvent&) {
  const double silent = (ros::WallTime::now() - last_frame_wall_).toSec();
  if (silent >= 5.0)
    NODELET_WARN("no feature frames on %s for %.0f s (is kinect_vo/FeatureFrontend running and getting images?)",
                 frame_sub_.getTopic().c_str(), silent);
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::PoseEstimatorNodelet, nodelet::Nodelet)
