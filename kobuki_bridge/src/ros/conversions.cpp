#include "kobuki_bridge/ros/conversions.h"

#include <algorithm>
#include <cmath>

#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>

#include "kobuki_bridge/constants.h"

namespace kobuki_bridge {
namespace convert {
std::string normaliseFrameId(const std::string& frame_id) {
  const std::size_t first = frame_id.find_first_not_of('/');
  return first == std::string::npos ? std::string() : frame_id.substr(first);
}

geometry_msgs::Quaternion yawToQuaternion(double yaw) {
  tf2::Quaternion q;
  q.setRPY(0.0, 0.0, yaw);
  geometry_msgs::Quaternion out;
  out.x = q.x();
  out.y = q.y();
  out.z = q.z();
  out.w = q.w();
  return out;
}

double quaternionToYaw(const geometry_msgs::Quaternion& q) {
  tf2::Quaternion tq(q.x, q.y, q.z, q.w);
  if (tq.length2() < 1e-12) return 0.0;
  tq.normalize();
  double roll, pitch, yaw;
  tf2::Matrix3x3(tq).getRPY(roll, pitch, yaw);
  return yaw;
}

Twist2D fromTwist(const geometry_msgs::Twist& twist) {
  Twist2D t;
  t.linear = twist.linear.x;
  t.angular = twist.angular.z;
  return t;
}

nav_msgs::OdometryPtr toOdometry(const Pose2D& pose, const Twist2D& twist, const ros::Time& stamp,
                                 const std::string& odom_frame, const std::string& base_frame, const Covariances& c) {
  nav_msgs::OdometryPtr odom(new nav_msgs::Odometry);
  odom->header.stamp = stamp;
  odom->header.frame_id = odom_frame;
  odom->child_frame_id = base_frame;
  odom->pose.pose.position.x = pose.x;
  odom->pose.pose.position.y = pose.y;
  odom->pose.pose.orientation = yawToQuaternion(pose.theta);
  odom->twist.twist.linear.x = twist.linear;
  odom->twist.twist.angular.z = twist.angular;
  // 6x6 row-major (x, y, z, roll, pitch, yaw)
  const double pose_diag[6] = {c.pose_xy, c.pose_xy, c.unobserved, c.unobserved, c.unobserved, c.pose_yaw};
  const double twist_diag[6] = {c.twist_linear, c.twist_linear, c.unobserved,
                                c.unobserved,   c.unobserved,   c.twist_angular};
  for (int i = 0; i < 6; ++i) {
    odom->pose.covariance[static_cast<std::size_t>(i * 7)] = pose_diag[i];
    odom->twist.covariance[static_cast<std::size_t>(i * 7)] = twist_diag[i];
  }
  return odom;
}

geometry_msgs::TransformStamped toTransform(const Pose2D& pose, const ros::Time& stamp, const std::string& odom_frame,
                                            const std::string& base_frame) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = odom_frame;
  t.child_frame_id = base_frame;
  t.transform.translation.x = pose.x;
  t.transform.translation.y = pose.y;
  t.transform.rotation = yawToQuaternion(pose.theta);
  return t;
}

sensor_msgs::ImuPtr toImu(double heading, double yaw_rate, const protocol::RawGyro* raw, const ros::Time& stamp,
                          const std::string& frame, const Covariances& c) {
  sensor_msgs::ImuPtr imu(new sensor_msgs::Imu);
  imu->header.stamp = stamp;
  imu->header.frame_id = frame;
  imu->orientation = yawToQuaternion(heading);
  imu->orientation_covariance = {c.unobserved, 0, 0, 0, c.unobserved, 0, 0, 0, c.pose_yaw};
  imu->angular_velocity.z = yaw_rate;
  double xy_variance = c.unobserved;
  if (raw && !raw->samples.empty()) {
    const auto rate = protocol::RawGyro::toRobotAxes(raw->samples.back());
    imu->angular_velocity.x = rate.x;
    imu->angular_velocity.y = rate.y;
    xy_variance = c.twist_angular;
  }
  imu->angular_velocity_covariance = {xy_variance, 0, 0, 0, xy_variance, 0, 0, 0, c.twist_angular};
  imu->linear_acceleration_covariance[0] = -1.0;
  return imu;
}

sensor_msgs::ImuPtr toRawImu(const protocol::RawGyro& raw, const ros::Time& stamp, const std::string& frame,
                             double rate_variance) {
  sensor_msgs::ImuPtr imu(new sensor_msgs::Imu);
  imu->header.stamp = stamp;
  imu->header.frame_id = frame;
  imu->orientation.w = 1.0;
  imu->orientation_covariance[0] = -1.0;
  if (!raw.samples.empty()) {
    const auto rate = protocol::RawGyro::toRobotAxes(raw.samples.back());
    imu->angular_velocity.x = rate.x;
    imu->angular_velocity.y = rate.y;
    imu->angular_velocity.z = rate.z;
  }
  imu->angular_velocity_covariance = {rate_variance, 0, 0, 0, rate_variance, 0, 0, 0, rate_variance};
  imu->linear_acceleration_covariance[0] = -1.0;
  return imu;
}

SensorStatePtr toSensorState(const protocol::BasicSensors& s, const protocol::CliffAdc* cliff,
                             const protocol::MotorCurrent* current, const ros::Time& stamp) {
  SensorStatePtr msg(new SensorState);
  msg->header.stamp = stamp;
  msg->time_stamp = s.timestamp;
  msg->bumper = s.bumper;
  msg->wheel_drop = s.wheel_drop;
  msg->cliff = s.cliff;
  msg->left_encoder = s.left_encoder;
  msg->right_encoder = s.right_encoder;
  msg->left_pwm = s.left_pwm;
  msg->right_pwm = s.right_pwm;
  msg->buttons = s.buttons;
  msg->charger = s.charger;
  msg->battery_voltage = static_cast<float>(s.battery * protocol::kBatteryVoltageUnit);
  msg->over_current = s.overcurrent;
  if (cliff) msg->cliff_adc = {cliff->right, cliff->central, cliff->left};
  if (current) msg->motor_current = {current->left, current->right};
  return msg;
}

sensor_msgs::BatteryStatePtr toBatteryState(double voltage, uint8_t charger, const BatteryThresholds& t,
                                            const ros::Time& stamp) {
  sensor_msgs::BatteryStatePtr b(new sensor_msgs::BatteryState);
  b->header.stamp = stamp;
  b->voltage = static_cast<float>(voltage);
  b->current = std::nanf("");
  b->charge = std::nanf("");
  b->capacity = std::nanf("");
  b->design_capacity = std::nanf("");
  const double span = t.full - t.dangerous;
  b->percentage = static_cast<float>(span > 0.0 ? std::clamp((voltage - t.dangerous) / span, 0.0, 1.0) : 0.0);
  switch (charger) {
    case SensorState::CHARGER_DISCHARGING:
      b->power_supply_status = sensor_msgs::BatteryState::POWER_SUPPLY_STATUS_DISCHARGING;
      break;
    case SensorState::CHARGER_DOCKING_CHARGING:
    case SensorState::CHARGER_ADAPTER_CHARGING:
      b->power_supply_status = sensor_msgs::BatteryState::POWER_SUPPLY_STATUS_CHARGING;
      break;
    case SensorState::CHARGER_DOCKING_CHARGED:
    case SensorState::CHARGER_ADAPTER_CHARGED:
      b->power_supply_status = sensor_msgs::BatteryState::POWER_SUPPLY_STATUS_FULL;
      break;
    default:
      b->power_supply_status = sensor_msgs::BatteryState::POWER_SUPPLY_STATUS_UNKNOWN;
      break;
  }
  b->power_supply_health = voltage < t.dangerous ? sensor_msgs::BatteryState::POWER_SUPPLY_HEALTH_DEAD
                                                 : sensor_msgs::BatteryState::POWER_SUPPLY_HEALTH_GOOD;
  b->power_supply_technology = sensor_msgs::BatteryState::POWER_SUPPLY_TECHNOLOGY_LION;
  b->present = true;
  return b;
}
}  // namespace convert
}  // namespace kobuki_bridge
