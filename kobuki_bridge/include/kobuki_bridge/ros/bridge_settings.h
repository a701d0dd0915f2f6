// The KobukiBridge nodelet's parameters (config/kobuki_bridge.yaml documents each with type, unit and default),
// read from its private namespace and checked in one place.
#pragma once

#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "kobuki_bridge/ros/conversions.h"
#include "kobuki_bridge/kobuki_driver.h"

namespace kobuki_bridge {
struct BridgeSettings {
  std::string port = "/dev/kobuki";
  std::string odom_frame = "odom", base_frame = "base_footprint", imu_frame = "base_link";
  bool publish_tf = true;
  bool publish_encoder_odom = false;
  double link_timeout = 0.1;       ///< [s] no valid packet for longer: the link diagnostic is ERROR
  double reconnect_timeout = 1.0;  ///< [s] no valid packet for longer: close and reopen the port
  double retry_period = 0.5;       ///< [s] between attempts to open the port
  convert::Covariances covariances;
  convert::BatteryThresholds battery;
  DriverConfig driver;
};

/// Reads every parameter. Values that cannot move the base (frame ids, link timeouts, battery thresholds) are
/// mended or fall back to their defaults, each with a line in `warnings`. Limits are never replaced by
/// guesses: they are kept as given, and when one is invalid `limit_problems` says why (the driver then refuses
/// to drive: every command a stop, cmd_vel and goals refused with the reason).
BridgeSettings loadBridgeSettings(const ros::NodeHandle& pnh, std::vector<std::string>& warnings,
                                  std::string& limit_problems);

/// One line for the log: heading source, limits, ramps and link timeouts.
std::string describe(const BridgeSettings& settings);
}  // namespace kobuki_bridge
