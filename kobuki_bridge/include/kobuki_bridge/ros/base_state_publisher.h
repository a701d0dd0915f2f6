// The base's state as ROS outputs: odom (and odom_encoder), TF odom -> base, imu/data, imu/data_raw,
// sensors/state and sensors/battery (1 Hz, latched). Called from the bridge's I/O thread after each feedback.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <ros/ros.h>
#include <tf2_ros/transform_broadcaster.h>

#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/payloads.h"
#include "kobuki_bridge/ros/bridge_settings.h"

namespace kobuki_bridge {
/// The driver's estimates at one feedback, copied out under the driver's lock.
struct BaseEstimates {
  Pose2D pose, encoder_pose;
  Twist2D twist, encoder_twist;
  std::optional<double> heading;  ///< gyro heading [rad], once known
  double yaw_rate = 0.0;          ///< [rad/s]
};

class BaseStatePublisher {
 public:
  /// Advertises the topics in `nh` (relative names, so namespaces and remaps work).
  BaseStatePublisher(ros::NodeHandle& nh, const BridgeSettings& settings);

  /// Publishes what one feedback packet carries; nothing without its basic sensors.
  void publish(const protocol::Feedback& feedback, const BaseEstimates& estimates, const ros::Time& stamp);

  /// The topics, for the start-up log line.
  std::string describe() const;

 private:
  const BridgeSettings& settings_;
  ros::Publisher odom_pub_, encoder_odom_pub_, imu_pub_, imu_raw_pub_, sensors_pub_, battery_pub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  ros::Time last_battery_publish_;
};
}  // namespace kobuki_bridge
