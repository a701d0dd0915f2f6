// The MapServer nodelet's declaration, shared by its two source files: map_server_nodelet.cpp (start-up, the
// synchroniser's callbacks, the worker thread and insertion) and map_server_services.cpp (services,
// reconfigure, diagnostics and the input watchdog).
#pragma once

#include <octomap_sink/MapServerConfig.h>
#include <octomap_sink/keyframe_map.h>
#include <octomap_sink/occupancy_map.h>
#include <octomap_sink/safe_files.h>
#include <octomap_sink/map_statistics.h>
#include <octomap_sink/ros/conversions.h>
#include <octomap_sink/ros/map_outputs.h>
#include <octomap_sink/ros/map_server_settings.h>

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <geometry_msgs/PoseStamped.h>
#include <kinect_vo_msgs/GetOctomap.h>
#include <kinect_vo_msgs/KeyframeGraph.h>
#include <kinect_vo_msgs/MessageAddress.h>
#include <kinect_vo_msgs/Octomap.h>
#include <kinect_vo_msgs/SaveFile.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <std_srvs/Trigger.h>
#include <visualization_msgs/MarkerArray.h>

#include <boost/bind/bind.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

namespace octomap_sink {
// Seconds without input before the watchdog says so [s].
constexpr double kInputTimeout = 5.0;

class MapServerNodelet : public nodelet::Nodelet {
 public:
  ~MapServerNodelet() override;

 private:
  using SyncPolicy = message_filters::sync_policies::ExactTime<sensor_msgs::PointCloud2, geometry_msgs::PoseStamped>;

  struct Frame {
    sensor_msgs::PointCloud2ConstPtr cloud;
    geometry_msgs::PoseStampedConstPtr pose;
  };

  void onInit() override;
  void countCloud(const sensor_msgs::PointCloud2ConstPtr& cloud);
  void frameCallback(const sensor_msgs::PointCloud2ConstPtr& cloud, const geometry_msgs::PoseStampedConstPtr& pose);
  void graphCallback(const kinect_vo_msgs::KeyframeGraphConstPtr& msg);
  void workerLoop();
  void loadMapFile();
  void insertFrame(const Frame& frame);
  void warnAboutFrame(const ros::Time& stamp, const std::string& problem);
  void refuseFrame(const ros::Time& stamp, const std::string& problem);
  void publishOutdated();
  void requestPublish();
  void acknowledge(const ros::Time& stamp);
  std_msgs::Header mapHeader() const;  // caller holds map_mutex_
  bool saveMap(kinect_vo_msgs::SaveFile::Request& request, kinect_vo_msgs::SaveFile::Response& response);
  bool resetMap(std_srvs::Trigger::Request& request, std_srvs::Trigger::Response& response);
  bool getMap(kinect_vo_msgs::GetOctomap::Request& request, kinect_vo_msgs::GetOctomap::Response& response);
  // With a keyframe graph: the map rebuilt from the keyframe clouds at its poses, else the live one. `what` says which.
  std::string saveCurrentMap(const std::string& path, std::string& what);
  static std::string saveTo(const OccupancyMap& map, const std::string& path);
  std::string resolveOutputPath(const std::string& requested, std::string& resolved) const;
  void setUpOutputDirectory();
  void reconfigure(MapServerConfig& config, uint32_t level);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void checkInput(const ros::WallTimerEvent& event);

  MapServerSettings settings_;            // parameters, fixed after onInit (the projected window is live, see below)
  std::string output_directory_problem_;  // why output_directory is unusable; empty when fine
  std::string cloud_topic_, pose_topic_, graph_topic_;

  // The map and what belongs to it, guarded by map_mutex_.
  mutable std::shared_mutex map_mutex_;
  std::unique_ptr<OccupancyMap> map_;
  std::string map_frame_;  // settings_.frame_id, or the corrected frame of the keyframe graph once one came
  ros::Time last_stamp_;   // stamp of the last inserted cloud; zero: none since start or reset
  // False while the worker loads map_file; the services refuse until then.
  std::atomic<bool> map_ready_{false};

  // Bumped on every change of the map / of the projected window; outputs are republished when
  // they are older. Written under map_mutex_ (map) or reconfigure (window).
  std::atomic<std::uint64_t> map_revision_{1};
  std::atomic<std::uint64_t> window_revision_{1};
  std::atomic<double> projected_min_z_{0.0};
  std::atomic<double> projected_max_z_{0.0};

  // Hand-over from the synchroniser to the worker, guarded by queue_mutex_.
  std::mutex queue_mutex_;
  std::condition_variable wake_;
  std::deque<Frame> pending_;
  bool stop_ = false;
  bool publish_requested_ = false;

  // Keyframe clouds and the background rebuild (thread-safe itself); holds a reference to *map_ and map_mutex_, so
  // the destructor resets it before either goes.
  std::unique_ptr<MapFollower> follower_;
  std::atomic<std::uint64_t> graphs_received_{0}, graphs_refused_{0};
  ProblemThrottle graph_throttle_;  // graph callback only

  // Worker thread only.
  std::uint64_t counted_revision_ = 0;
  ProblemThrottle problem_throttle_;

  // Statistics for the diagnostics and the input watchdog, guarded by stats_mutex_.
  std::mutex stats_mutex_;
  MapStatistics stats_;

  std::thread worker_;

  // Declared last so they are destroyed first: no callback reaches a half-destroyed object.
  std::unique_ptr<MapOutputs> outputs_;
  ros::Publisher address_pub_, taken_pub_;
  ros::ServiceServer save_srv_, reset_srv_, get_srv_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<MapServerConfig>> reconfigure_server_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::WallTimer diagnostics_timer_, input_timer_;
  ros::Subscriber graph_sub_;
  message_filters::Subscriber<sensor_msgs::PointCloud2> cloud_sub_;
  message_filters::Subscriber<geometry_msgs::PoseStamped> pose_sub_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
};

}  // namespace octomap_sink
