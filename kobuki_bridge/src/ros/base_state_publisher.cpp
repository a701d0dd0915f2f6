#include "kobuki_bridge/ros/base_state_publisher.h"

#include <nav_msgs/Odometry.h>
#include <sensor_msgs/BatteryState.h>
#include <sensor_msgs/Imu.h>

#include "kobuki_bridge/SensorState.h"
#include "kobuki_bridge/ros/conversions.h"

namespace kobuki_bridge {
BaseStatePublisher::BaseStatePublisher(ros::NodeHandle& nh, const BridgeSettings& settings) : settings_(settings) {
  odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
  if (settings_.publish_encoder_odom) encoder_odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom_encoder", 10);
  imu_pub_ = nh.advertise<sensor_msgs::Imu>("imu/data", 10);
  imu_raw_pub_ = nh.advertise<sensor_msgs::Imu>("imu/data_raw", 10);
  sensors_pub_ = nh.advertise<SensorState>("sensors/state", 10);
  battery_pub_ = nh.advertise<sensor_msgs::BatteryState>("sensors/battery", 1, true);
  if (settings_.publish_tf) tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();
}

std::string BaseStatePublisher::describe() const {
  std::string topics = odom_pub_.getTopic();
  if (settings_.publish_encoder_odom) topics += " + " + encoder_odom_pub_.getTopic();
  for (const ros::Publisher* p : {&imu_pub_, &imu_raw_pub_, &sensors_pub_, &battery_pub_})
    topics += ", " + p->getTopic();
  if (settings_.publish_tf) topics += ", TF " + settings_.odom_frame + " -> " + settings_.base_frame;
  return topics;
}

void BaseStatePublisher::publish(const protocol::Feedback& feedback, const BaseEstimates& estimates,
                                 const ros::Time& stamp) {
  if (!feedback.basic_sensors) return;
  odom_pub_.publish(convert::toOdometry(estimates.pose, estimates.twist, stamp, settings_.odom_frame,
                                        settings_.base_frame, settings_.covariances));
  if (settings_.publish_encoder_odom)
    encoder_odom_pub_.publish(convert::toOdometry(estimates.encoder_pose, estimates.encoder_twist, stamp,
                                                  settings_.odom_frame, settings_.base_frame, settings_.covariances));
  if (tf_broadcaster_)
    tf_broadcaster_->sendTransform(
        convert::toTransform(estimates.pose, stamp, settings_.odom_frame, settings_.base_frame));
  if (estimates.heading && feedback.inertial)
    imu_pub_.publish(convert::toImu(*estimates.heading, estimates.yaw_rate,
                                    feedback.raw_gyro ? &*feedback.raw_gyro : nullptr, stamp, settings_.imu_frame,
                                    settings_.covariances));
  if (feedback.raw_gyro && !feedback.raw_gyro->samples.empty())
    imu_raw_pub_.publish(
        convert::toRawImu(*feedback.raw_gyro, stamp, settings_.imu_frame, settings_.covariances.twist_angular));
  sensors_pub_.publish(convert::toSensorState(*feedback.basic_sensors,
                                              feedback.cliff_adc ? &*feedback.cliff_adc : nullptr,
                                              feedback.motor_current ? &*feedback.motor_current : nullptr, stamp));
  if (last_battery_publish_.isZero() || stamp < last_battery_publish_ ||
      (stamp - last_battery_publish_).toSec() >= 1.0) {
    battery_pub_.publish(convert::toBatteryState(feedback.basic_sensors->battery * protocol::kBatteryVoltageUnit,
                                                 feedback.basic_sensors->charger, settings_.battery, stamp));
    last_battery_publish_ = stamp;
  }
}
}  // namespace kobuki_bridge
