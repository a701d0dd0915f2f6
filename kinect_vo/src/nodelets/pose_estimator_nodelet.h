#pragma once
// kinect_vo/PoseEstimator's declaration, shared by its two files: pose_estimator_nodelet.cpp (parameters, frames,
// publishing) and pose_estimator_services.cpp (TF lookups, the back-end's outputs, services, reconfiguration). See
// the former.

#include <memory>

#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/PoseStamped.h>
#include <kinect_vo/PoseEstimatorConfig.h>
#include <kinect_vo_msgs/FeatureFrame.h>
#include <kinect_vo_msgs/KeyframeGraph.h>
#include <kinect_vo_msgs/MessageAddress.h>
#include <kinect_vo_msgs/SaveFile.h>
#include <kinect_vo_msgs/VoStatus.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include "kinect_vo/backend.h"
#include "kinect_vo/corrected_path.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/ros/vo_params.h"
#include "kinect_vo/tracker.h"

namespace kinect_vo {

class PoseEstimatorNodelet : public nodelet::Nodelet {
 private:
  void onInit() override;
  void frameCallback(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  void handleFrame(const kinect_vo_msgs::FeatureFrameConstPtr& msg);
  // Counts gaps in frame_index and publishes the status of `frame` (every frame has one).
  void publishStatus(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame);
  void publish(const kinect_vo_msgs::FeatureFrame& msg, const TrackedFrame& frame);
  // vo/path (corrected with the back-end) from path_, with `stamp`.
  void publishPath(const ros::Time& stamp);
  // With the back-end: its topics, timer and diagnostics.
  void startBackendOutputs(ros::NodeHandle& nh);
  // With the back-end: a snapshot whenever its keyframes or revision changed since the last one (then vo/path
  // follows it and vo/keyframe_graph is published). True when there was a new one.
  bool updateBackendOutputs();
  // The back-end's worker may change the graph between frames (and after the last one): vo/keyframe_graph and
  // vo/path follow, and vo/loop_markers goes out at loop_markers/publish_rate.
  void backendTimer(const ros::WallTimerEvent&);
  // Resolves `requested` inside output_directory (created if missing); the reason when it cannot.
  std::string outputPath(const std::string& requested, std::string& resolved) const;
  // target_T_source at `when` from TF. Empty on success; else why not, with `refused` set when TF has the
  // transform but it is unusable (a broken URDF or a rogue publisher), clear when TF does not have it.
  std::string lookUp(const std::string& target, const std::string& source, const ros::Time& when,
                     Eigen::Isometry3d& out, bool& refused) const;
  // odom_frame -> base_frame at `stamp` (or the newest), for the motion prior; false when there is none.
  bool baseOdometry(const ros::Time& stamp, Eigen::Isometry3d& odom_T_base) const;
  // False while the mount is unknown or invalid; `why` then says what is missing.
  bool resolveMount(const std::string& camera_frame, std::string& why);
  void publishMapToOdom(const ros::Time& stamp, const Eigen::Isometry3d& map_T_base);
  bool resetService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  // Writes the trajectory files for a save_trajectory request resolved to `path`; the reason when it cannot.
  std::string saveTrajectories(const std::string& path, std::string& written);
  bool saveTrajectoryService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  bool saveLandmarksService(kinect_vo_msgs::SaveFile::Request& req, kinect_vo_msgs::SaveFile::Response& res);
  void reconfigure(PoseEstimatorConfig& values, uint32_t level);
  void checkInput(const ros::WallTimerEvent&);

  // Parameters (fixed after onInit).
  std::string odom_frame_ = "odom", map_frame_ = "map", base_frame_ = "base_footprint", fixed_frame_;
  bool publish_tf_ = true, publish_map_to_odom_ = false;
  double mount_timeout_ = 5.0;      // [s] wall
  double odom_wait_ = 0.1;          // [s] wall
  double landmarks_period_ = 1.0;   // [s]
  double path_period_ = 0.5;        // [s]
  int path_max_poses_ = 10000;      // [-]
  double loop_markers_rate_ = 1.0;  // [Hz, wall]
  std::string output_directory_;    // save_trajectory / save_landmarks write only inside it
  bool pcd_binary_ = true;
  bool debug_addresses_ = false;
  bool base_motion_prior_ = true;

  ros::Subscriber frame_sub_;
  ros::Publisher odom_pub_, path_pub_, status_pub_, landmarks_pub_, camera_pose_pub_, address_pub_;
  ros::Publisher keyframe_graph_pub_, loop_markers_pub_;  // only with the back-end
  ros::ServiceServer reset_srv_, save_trajectory_srv_, save_landmarks_srv_;
  ros::WallTimer input_watchdog_, backend_timer_;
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
  CorrectedPath path_;         // base_frame in map_frame with the back-end, else in the fixed frame
  bool path_changed_ = false;  // moved by a new revision since vo/path was last published
  // The last snapshot taken (what vo/keyframe_graph and vo/loop_markers show) and the frame's segment then.
  BackendSnapshot snapshot_;
  bool have_snapshot_ = false;
  uint32_t snapshot_segment_ = 0;
  ros::Time last_stamp_;  // the newest frame's
  bool have_last_ = false;
  ros::Time last_landmarks_pub_, last_path_pub_;
  uint32_t last_index_ = 0;
  uint32_t gaps_ = 0;              // frames missing between the front-end and us [-]
  uint32_t upstream_dropped_ = 0;  // the front-end's own count [-]
  kinect_vo_msgs::VoStatus last_status_;
  ros::WallTime last_frame_wall_;
};

}  // namespace kinect_vo
