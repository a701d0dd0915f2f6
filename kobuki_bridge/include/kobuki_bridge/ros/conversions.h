// The one place where ROS messages and core types meet. Every function returns a freshly
// allocated message (a boost::shared_ptr for zero-copy publishing) or a value; nothing is shared.
#pragma once

#include <string>

#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/BatteryState.h>
#include <sensor_msgs/Imu.h>

#include "kobuki_bridge/SensorState.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/packet.h"

namespace kobuki_bridge {
namespace convert {
/// A frame id as tf2 wants it: without leading '/' (tf1's global prefix; tf2 ids are relative).
/// Every frame id from a parameter goes through it. "/odom" -> "odom"; "/" -> "".
std::string normaliseFrameId(const std::string& frame_id);

/// Diagonal covariances of the published odometry and IMU.
struct Covariances {
  double pose_xy = 1e-3;        ///< [m^2]
  double pose_yaw = 1e-3;       ///< [rad^2]
  double twist_linear = 1e-3;   ///< [(m/s)^2]
  double twist_angular = 1e-3;  ///< [(rad/s)^2]
  /// For the unobserved components (z, roll, pitch) [m^2 or rad^2].
  double unobserved = 1e6;
};

/// Battery voltage thresholds [V].
struct BatteryThresholds {
  double full = 16.5;
  double low = 14.0;
  double dangerous = 13.2;
};

geometry_msgs::Quaternion yawToQuaternion(double yaw);
/// Yaw [rad] of a quaternion (rotation about z after roll and pitch are dropped).
double quaternionToYaw(const geometry_msgs::Quaternion& q);

/// Body velocity of a Twist (linear.x [m/s], angular.z [rad/s]; the rest is ignored).
Twist2D fromTwist(const geometry_msgs::Twist& twist);

/// nav_msgs/Odometry: pose in odom_frame, twist in base_frame, diagonal covariances.
nav_msgs::OdometryPtr toOdometry(const Pose2D& pose, const Twist2D& twist, const ros::Time& stamp,
                                 const std::string& odom_frame, const std::string& base_frame,
                                 const Covariances& covariances);

/// The odom_frame -> base_frame transform of pose.
geometry_msgs::TransformStamped toTransform(const Pose2D& pose, const ros::Time& stamp, const std::string& odom_frame,
                                            const std::string& base_frame);

/// REP-145 IMU message from the gyro: orientation is the gyro heading [rad] (roll and pitch
/// unobserved, so their variance is Covariances::unobserved), angular velocity z is the
/// firmware yaw rate [rad/s], x and y come from the last raw gyro sample if raw is not null.
/// No accelerometer: linear_acceleration_covariance[0] = -1.
sensor_msgs::ImuPtr toImu(double heading, double yaw_rate, const protocol::RawGyro* raw, const ros::Time& stamp,
                          const std::string& frame, const Covariances& covariances);

/// REP-145 raw IMU message (imu/data_raw) from the last raw gyro sample: no orientation
/// (orientation_covariance[0] = -1), no accelerometer. raw must hold at least one sample.
sensor_msgs::ImuPtr toRawImu(const protocol::RawGyro& raw, const ros::Time& stamp, const std::string& frame,
                             double rate_variance);

/// Everything of the basic sensors (plus cliff ADC and motor current when the packet had them).
SensorStatePtr toSensorState(const protocol::BasicSensors& sensors, const protocol::CliffAdc* cliff,
                             const protocol::MotorCurrent* current, const ros::Time& stamp);

/// Battery state from the voltage [V] and charger code; percentage linear between the
/// dangerous and the full voltage.
sensor_msgs::BatteryStatePtr toBatteryState(double voltage, uint8_t charger, const BatteryThresholds& thresholds,
                                            const ros::Time& stamp);
}  // namespace convert
}  // namespace kobuki_bridge
