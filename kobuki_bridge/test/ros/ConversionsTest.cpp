// Messages built from core types: frames, units, covariances, REP-145 conventions.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/ros/conversions.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::convert;

TEST(ConversionsTest, OdometryCarriesPoseTwistFramesAndDiagonalCovariance) {
  Pose2D pose;
  pose.x = 1.5;
  pose.y = -0.5;
  pose.theta = M_PI / 2.0;
  Twist2D twist;
  twist.linear = 0.3;
  twist.angular = -0.2;
  Covariances c;
  c.pose_xy = 0.01;
  c.pose_yaw = 0.02;
  const auto odom = toOdometry(pose, twist, ros::Time(12.5), "odom", "base_footprint", c);
  EXPECT_EQ(odom->header.frame_id, "odom");
  EXPECT_EQ(odom->child_frame_id, "base_footprint");
  EXPECT_EQ(odom->header.stamp, ros::Time(12.5));
  EXPECT_DOUBLE_EQ(odom->pose.pose.position.x, 1.5);
  EXPECT_NEAR(quaternionToYaw(odom->pose.pose.orientation), M_PI / 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(odom->twist.twist.linear.x, 0.3);
  EXPECT_DOUBLE_EQ(odom->twist.twist.angular.z, -0.2);
  EXPECT_DOUBLE_EQ(odom->pose.covariance[0], 0.01);
  EXPECT_DOUBLE_EQ(odom->pose.covariance[7], 0.01);
  EXPECT_DOUBLE_EQ(odom->pose.covariance[35], 0.02);
  EXPECT_DOUBLE_EQ(odom->pose.covariance[1], 0.0);
  EXPECT_GT(odom->pose.covariance[14], 1.0);  // z unobserved
}

TEST(ConversionsTest, TransformMatchesThePose) {
  Pose2D pose;
  pose.x = -2.0;
  pose.theta = -3.0;
  const auto t = toTransform(pose, ros::Time(1.0), "odom", "base_footprint");
  EXPECT_EQ(t.header.frame_id, "odom");
  EXPECT_EQ(t.child_frame_id, "base_footprint");
  EXPECT_DOUBLE_EQ(t.transform.translation.x, -2.0);
  EXPECT_NEAR(quaternionToYaw(t.transform.rotation), -3.0, 1e-12);
}

TEST(ConversionsTest, ImuFollowsRep145) {
  protocol::RawGyro raw;
  raw.samples.push_back({100, -200, 300});
  const auto imu = toImu(0.7, 0.25, &raw, ros::Time(2.0), "base_link", Covariances());
  EXPECT_NEAR(quaternionToYaw(imu->orientation), 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(imu->angular_velocity.z, 0.25);
  EXPECT_NEAR(imu->angular_velocity.x, 200 * 0.00875 * M_PI / 180.0, 1e-12);  // robot x = -raw y
  EXPECT_DOUBLE_EQ(imu->linear_acceleration_covariance[0], -1.0);             // no accelerometer
  EXPECT_GT(imu->orientation_covariance[0], 1.0);                             // roll unobserved
  EXPECT_LT(imu->orientation_covariance[8], 1.0);                             // yaw observed

  const auto data_raw = toRawImu(raw, ros::Time(2.0), "base_link", 1e-3);
  EXPECT_DOUBLE_EQ(data_raw->orientation_covariance[0], -1.0);
  EXPECT_NEAR(data_raw->angular_velocity.z, 300 * 0.00875 * M_PI / 180.0, 1e-12);
}

TEST(ConversionsTest, SensorStateAndBattery) {
  protocol::BasicSensors s;
  s.bumper = SensorState::BUMPER_LEFT;
  s.battery = 150;
  s.charger = SensorState::CHARGER_ADAPTER_CHARGING;
  protocol::CliffAdc cliff{1, 2, 3};
  const auto msg = toSensorState(s, &cliff, nullptr, ros::Time(3.0));
  EXPECT_EQ(msg->bumper, SensorState::BUMPER_LEFT);
  EXPECT_NEAR(msg->battery_voltage, 15.0, 1e-5);
  EXPECT_EQ(msg->cliff_adc[2], 3);
  EXPECT_EQ(msg->motor_current[0], 0);

  const auto battery = toBatteryState(15.0, s.charger, BatteryThresholds(), ros::Time(3.0));
  EXPECT_NEAR(battery->percentage, (15.0 - 13.2) / (16.5 - 13.2), 1e-6);
  EXPECT_EQ(battery->power_supply_status, sensor_msgs::BatteryState::POWER_SUPPLY_STATUS_CHARGING);
  EXPECT_EQ(toBatteryState(20.0, 0, BatteryThresholds(), ros::Time())->percentage, 1.0f);
  EXPECT_EQ(toBatteryState(12.0, 0, BatteryThresholds(), ros::Time())->power_supply_health,
            sensor_msgs::BatteryState::POWER_SUPPLY_HEALTH_DEAD);
}

TEST(ConversionsTest, TwistAndDegenerateQuaternion) {
  geometry_msgs::Twist t;
  t.linear.x = 0.2;
  t.linear.y = 5.0;  // a diff drive cannot: ignored
  t.angular.z = 1.0;
  const Twist2D v = fromTwist(t);
  EXPECT_DOUBLE_EQ(v.linear, 0.2);
  EXPECT_DOUBLE_EQ(v.angular, 1.0);
  geometry_msgs::Quaternion zero;
  zero.w = 0.0;
  EXPECT_EQ(quaternionToYaw(zero), 0.0);
}

TEST(ConversionsTest, FrameIdsLoseTheirLeadingSlashes) {
  EXPECT_EQ(normaliseFrameId("/odom"), "odom");
  EXPECT_EQ(normaliseFrameId("//robot/base_link"), "robot/base_link");
  EXPECT_EQ(normaliseFrameId("base_footprint"), "base_footprint");
  EXPECT_EQ(normaliseFrameId("/"), "");
  EXPECT_EQ(normaliseFrameId(""), "");
}
