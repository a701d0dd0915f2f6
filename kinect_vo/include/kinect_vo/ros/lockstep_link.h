#pragma once
// The ROS side of the DatasetPlayer's lock-step mode: its parameters, the subscriptions that feed the
// LockstepGate (vo/status; the map's acknowledgements), and the wait for the graph before the first frame.

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "kinect_vo/lockstep_gate.h"

namespace kinect_vo {

class LockstepLink {
 public:
  /// Reads lockstep, lockstep_timeout, lockstep_startup_timeout, lockstep_map_topic, lockstep_mount_frame,
  /// lockstep_mount_wait and lockstep_ready_topics (kinect_vo/config/nodelets.yaml) from `pnh` and, when lockstep
  /// is on, subscribes. `name` prefixes the log lines. Returns whether lockstep is on.
  bool start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name);
  bool enabled() const { return enabled_; }
  /// One line for the start-up log.
  std::string describe() const;

  /// Before the first frame: waits (at most lockstep_startup_timeout) until vo/status has a publisher, every
  /// ready topic a subscriber and, for at most lockstep_mount_wait, TF the mount frame -> `camera_frame`.
  /// False when `stop` was set or ROS shut down.
  bool waitForGraph(const std::string& camera_frame, const std::atomic<bool>& stop);

  /// The frame of `stamp` is about to go out.
  void expect(const ros::Time& stamp) { gate_.expect(static_cast<int64_t>(stamp.toNSec())); }
  /// Blocks until that frame is through or lockstep_timeout passed (then warns, throttled, and counts it).
  void waitThrough(int index, const ros::Time& stamp);
  /// Ends every wait at once (unloading).
  void stop() { gate_.stop(); }
  /// The timeouts so far, for the done line.
  std::string summary() const;

 private:
  bool enabled_ = false;
  double timeout_ = 10.0, startup_timeout_ = 60.0, mount_wait_ = 5.0;  // [s] wall
  std::string name_, map_topic_, mount_frame_ = "base_footprint";
  std::vector<std::string> ready_topics_{"vo/feature_frame"};
  ros::NodeHandle nh_;
  ros::Subscriber status_sub_, map_sub_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  LockstepGate gate_;
  int no_status_ = 0, no_map_ = 0;
};

}  // namespace kinect_vo
