#include "kinect_vo/ros/lockstep_link.h"

#include <chrono>
#include <cstdio>

#include <kinect_vo_msgs/VoStatus.h>
#include <std_msgs/Header.h>

#include "kinect_vo/ros/conversions.h"

namespace kinect_vo {
namespace {

// True when the master lists a subscriber of `topic` (resolved) other than `except_node` (empty: any).
bool masterListsSubscriber(const std::string& topic, const std::string& except_node) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return false;
  if (payload.getType() != XmlRpc::XmlRpcValue::TypeArray || payload.size() < 2) return false;
  XmlRpc::XmlRpcValue& subscribers = payload[1];  // [[topic, [node, ...]], ...]
  for (int i = 0; i < subscribers.size(); ++i) {
    if (static_cast<std::string>(subscribers[i][0]) != topic) continue;
    for (int n = 0; n < subscribers[i][1].size(); ++n)
      if (static_cast<std::string>(subscribers[i][1][n]) != except_node) return true;
  }
  return false;
}

}  // namespace

bool LockstepLink::start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name) {
  name_ = name;
  nh_ = nh;
  pnh.param("lockstep", enabled_, enabled_);
  pnh.param("lockstep_timeout", timeout_, timeout_);
  pnh.param("lockstep_startup_timeout", startup_timeout_, startup_timeout_);
  pnh.param("lockstep_map_topic", map_topic_, map_topic_);
  pnh.param("lockstep_mount_frame", mount_frame_, mount_frame_);
  pnh.param("lockstep_mount_wait", mount_wait_, mount_wait_);
  pnh.param("lockstep_ready_topics", ready_topics_, ready_topics_);
  mount_frame_ = convert::normaliseFrameId(mount_frame_);
  if (!(timeout_ > 0.0)) {
    ROS_WARN("%s: lockstep_timeout %.3f s is not positive: using 10 s", name_.c_str(), timeout_);
    timeout_ = 10.0;
  }
  if (!enabled_) return false;
  // Listening from the start: /tf_static is latched, and a listener added later in this process may never see
  // what the process received before.
  if (!mount_frame_.empty()) tf_listener_.reset(new tf2_ros::TransformListener(tf_buffer_, nh));
  status_sub_ =
      nh.subscribe<kinect_vo_msgs::VoStatus>("vo/status", 10, [this](const kinect_vo_msgs::VoStatusConstPtr& s) {
        const bool tracked = s->state == kinect_vo_msgs::VoStatus::TRACKING ||
                             s->state == kinect_vo_msgs::VoStatus::STATIC ||
                             s->state == kinect_vo_msgs::VoStatus::RECOVERED;
        gate_.statusArrived(static_cast<int64_t>(s->header.stamp.toNSec()), tracked);
      });
  if (!map_topic_.empty())
    map_sub_ = nh.subscribe<std_msgs::Header>(map_topic_, 10, [this](const std_msgs::HeaderConstPtr& h) {
      gate_.mapTook(static_cast<int64_t>(h->stamp.toNSec()));
    });
  return true;
}

std::string LockstepLink::describe() const {
  if (!enabled_) return "lock-step off";
  char timeout[32];
  std::snprintf(timeout, sizeof(timeout), "%.1f", timeout_);
  return "lock-step: the next frame after " + status_sub_.getTopic() +
         (map_sub_ ? " and, for tracked frames, " + map_sub_.getTopic() : std::string()) + " (timeout " + timeout +
         " s)";
}

bool LockstepLink::waitForGraph(const std::string& camera_frame, const std::atomic<bool>& stop) {
  // A first frame sent while a nodelet is still loading would be lost, one sent before the estimator knows the
  // camera mount refused.
  const ros::WallTime start = ros::WallTime::now();
  const ros::WallTime mount_give_up = start + ros::WallDuration(mount_wait_);
  const ros::WallTime give_up = start + ros::WallDuration(startup_timeout_);
  std::string missing;
  while (!stop && ros::ok()) {
    missing.clear();
    if (status_sub_.getNumPublishers() == 0) missing = "a publisher of " + status_sub_.getTopic();
    for (const std::string& topic : ready_topics_) {
      const std::string resolved = nh_.resolveName(topic);
      // The player's own subscriptions do not count: a recorder must be listening too.
      const bool own = resolved == status_sub_.getTopic() || (map_sub_ && resolved == map_sub_.getTopic());
      if (missing.empty() && !masterListsSubscriber(resolved, own ? ros::this_node::getName() : ""))
        missing = "a subscriber of " + resolved;
    }
    // Within lockstep_mount_wait only: robot_state_publisher may have latched it before this player listened.
    if (missing.empty() && tf_listener_ && ros::WallTime::now() < mount_give_up &&
        !tf_buffer_.canTransform(mount_frame_, camera_frame, ros::Time(0)))
      missing = "the transform " + mount_frame_ + " -> " + camera_frame;
    if (missing.empty() || ros::WallTime::now() > give_up) break;
    ROS_INFO_THROTTLE(5.0, "%s: lock-step: waiting for %s", name_.c_str(), missing.c_str());
    ros::WallDuration(0.05).sleep();
  }
  if (!missing.empty() && !stop && ros::ok())
    ROS_WARN("%s: lock-step: still no %s after %.0f s: starting anyway", name_.c_str(), missing.c_str(),
             startup_timeout_);
  tf_listener_.reset();
  // Without anyone acknowledging frames, a map cannot be waited for.
  const bool map_acknowledges = map_sub_ && map_sub_.getNumPublishers() > 0;
  gate_.setMapAcknowledges(map_acknowledges);
  if (map_sub_ && !map_acknowledges)
    ROS_WARN("%s: lock-step: nobody publishes %s: not waiting for the map", name_.c_str(), map_sub_.getTopic().c_str());
  return !stop && ros::ok();
}

void LockstepLink::waitThrough(int index, const ros::Time& stamp) {
  const LockstepGate::Outcome outcome = gate_.wait(
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_)));
  if (outcome != LockstepGate::Outcome::kNoStatus && outcome != LockstepGate::Outcome::kNoMap) return;
  const bool status = outcome == LockstepGate::Outcome::kNoStatus;
  ++(status ? no_status_ : no_map_);
  ROS_WARN_THROTTLE(5.0, "%s: lock-step: frame %d (%.6f s) got no %s in %.1f s: publishing the next one", name_.c_str(),
                    index, stamp.toSec(), status ? "status" : "map acknowledgement", timeout_);
}

std::string LockstepLink::summary() const {
  return "lock-step: " + std::to_string(no_status_) + " frames timed out without a status, " + std::to_string(no_map_) +
         " without the map's acknowledgement";
}

}  // namespace kinect_vo
