#include "kobuki_bridge/ros/bridge_settings.h"

#include <cstdarg>
#include <cstdio>

namespace kobuki_bridge {
namespace {
__attribute__((format(printf, 2, 3))) void warn(std::vector<std::string>& warnings, const char* format, ...) {
  char line[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof(line), format, args);
  va_end(args);
  warnings.emplace_back(line);
}
}  // namespace

BridgeSettings loadBridgeSettings(const ros::NodeHandle& pnh, std::vector<std::string>& warnings,
                                  std::string& limit_problems) {
  BridgeSettings s;
  pnh.param("port", s.port, std::string("/dev/kobuki"));
  const std::pair<const char*, std::string*> frames[] = {
      {"odom_frame", &s.odom_frame}, {"base_frame", &s.base_frame}, {"imu_frame", &s.imu_frame}};
  const char* const defaults[] = {"odom", "base_footprint", "base_link"};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& [name, frame] = frames[i];
    pnh.param(name, *frame, std::string(defaults[i]));
    const std::string normalised = convert::normaliseFrameId(*frame);
    if (normalised.empty()) {
      warn(warnings, "%s '%s' names no frame; using %s", name, frame->c_str(), defaults[i]);
      *frame = defaults[i];
    } else if (normalised != *frame) {
      warn(warnings, "%s '%s' starts with '/'; using '%s' (tf2 frame ids are relative)", name, frame->c_str(),
           normalised.c_str());
      *frame = normalised;
    }
  }
  pnh.param("publish_tf", s.publish_tf, true);
  pnh.param("publish_encoder_odom", s.publish_encoder_odom, false);

  OdometryConfig& odo = s.driver.odometry;
  std::string heading;
  pnh.param("odometry/heading_source", heading, std::string("gyro"));
  if (heading == "encoder")
    odo.heading_source = HeadingSource::Encoder;
  else {
    if (heading != "gyro")
      warn(warnings, "odometry/heading_source '%s' is neither 'gyro' nor 'encoder'; using gyro", heading.c_str());
    odo.heading_source = HeadingSource::Gyro;
  }
  pnh.param("odometry/max_plausible_wheel_speed", odo.max_plausible_wheel_speed, odo.max_plausible_wheel_speed);
  pnh.param("odometry/max_plausible_angular_speed", odo.max_plausible_angular_speed, odo.max_plausible_angular_speed);
  pnh.param("odometry/max_sample_gap", odo.max_sample_gap, odo.max_sample_gap);
  pnh.param("robot/wheel_base", odo.wheel_base, odo.wheel_base);
  pnh.param("robot/wheel_radius", odo.wheel_radius, odo.wheel_radius);
  pnh.param("robot/ticks_per_wheel_revolution", odo.ticks_per_wheel_revolution, odo.ticks_per_wheel_revolution);

  pnh.param("cmd_vel/timeout", s.driver.cmd_vel_timeout, s.driver.cmd_vel_timeout);
  pnh.param("cmd_vel/max_linear_speed", s.driver.max_linear_speed, s.driver.max_linear_speed);
  pnh.param("cmd_vel/max_angular_speed", s.driver.max_angular_speed, s.driver.max_angular_speed);
  pnh.param("sensor_timeout", s.driver.sensor_timeout, s.driver.sensor_timeout);

  MotionConfig& m = s.driver.motion;
  pnh.param("motion/max_linear_speed", m.max_linear_speed, m.max_linear_speed);
  pnh.param("motion/max_angular_speed", m.max_angular_speed, m.max_angular_speed);
  pnh.param("motion/linear_acceleration", m.linear_acceleration, m.linear_acceleration);
  pnh.param("motion/angular_acceleration", m.angular_acceleration, m.angular_acceleration);
  pnh.param("motion/linear_gain", m.linear_gain, m.linear_gain);
  pnh.param("motion/angular_gain", m.angular_gain, m.angular_gain);
  pnh.param("motion/heading_gain", m.heading_gain, m.heading_gain);
  pnh.param("motion/max_heading_correction", m.max_heading_correction, m.max_heading_correction);
  pnh.param("motion/min_linear_speed", m.min_linear_speed, m.min_linear_speed);
  pnh.param("motion/min_angular_speed", m.min_angular_speed, m.min_angular_speed);
  pnh.param("motion/distance_tolerance", m.distance_tolerance, m.distance_tolerance);
  pnh.param("motion/angle_tolerance", m.angle_tolerance, m.angle_tolerance);
  pnh.param("motion/timeout_factor", m.timeout_factor, m.timeout_factor);
  pnh.param("motion/timeout_margin", m.timeout_margin, m.timeout_margin);
  pnh.param("motion/max_distance", m.max_distance, m.max_distance);
  pnh.param("motion/max_angle", m.max_angle, m.max_angle);
  pnh.param("motion/max_overshoot_distance", m.max_overshoot_distance, m.max_overshoot_distance);
  pnh.param("motion/max_overshoot_angle", m.max_overshoot_angle, m.max_overshoot_angle);

  pnh.param("link/timeout", s.link_timeout, s.link_timeout);
  pnh.param("link/reconnect_timeout", s.reconnect_timeout, s.reconnect_timeout);
  pnh.param("link/retry_period", s.retry_period, s.retry_period);
  pnh.param("covariance/pose_xy", s.covariances.pose_xy, s.covariances.pose_xy);
  pnh.param("covariance/pose_yaw", s.covariances.pose_yaw, s.covariances.pose_yaw);
  pnh.param("covariance/twist_linear", s.covariances.twist_linear, s.covariances.twist_linear);
  pnh.param("covariance/twist_angular", s.covariances.twist_angular, s.covariances.twist_angular);
  pnh.param("battery/full_voltage", s.battery.full, s.battery.full);
  pnh.param("battery/low_voltage", s.battery.low, s.battery.low);
  pnh.param("battery/dangerous_voltage", s.battery.dangerous, s.battery.dangerous);

  // Limits are never replaced by guesses: an invalid one (negative, zero, non-finite, beyond the base)
  // makes the driver refuse to drive (every command a stop; cmd_vel and goals refused with the reason,
  // diagnostics "Parameters" ERROR). Odometry, sensors and diagnostics keep working.
  limit_problems = validate(s.driver);
  if (m.max_angular_speed > kMaxReliableAngularSpeed)
    warn(warnings, "motion/max_angular_speed %.2f rad/s exceeds what the gyro measures reliably (%.2f rad/s)",
         m.max_angular_speed, kMaxReliableAngularSpeed);
  if (s.driver.max_angular_speed > kMaxReliableAngularSpeed)
    warn(warnings, "cmd_vel/max_angular_speed %.2f rad/s exceeds what the gyro measures reliably (%.2f rad/s)",
         s.driver.max_angular_speed, kMaxReliableAngularSpeed);
  if (!(s.link_timeout > 0.0) || !(s.reconnect_timeout > s.link_timeout) || !(s.retry_period > 0.0)) {
    warn(warnings,
         "link/timeout (%.2f s) must be > 0 and < link/reconnect_timeout (%.2f s), retry_period (%.2f s) > 0; "
         "using 0.1, 1.0, 0.5 s",
         s.link_timeout, s.reconnect_timeout, s.retry_period);
    s.link_timeout = 0.1;
    s.reconnect_timeout = 1.0;
    s.retry_period = 0.5;
  }
  if (!(s.battery.full > s.battery.low && s.battery.low > s.battery.dangerous)) {
    warn(warnings, "battery voltages must satisfy full > low > dangerous; using 16.5, 14.0, 13.2 V");
    s.battery = convert::BatteryThresholds();
  }
  return s;
}

std::string describe(const BridgeSettings& s) {
  const MotionConfig& m = s.driver.motion;
  char line[512];
  std::snprintf(line, sizeof(line),
                "heading from %s; cmd_vel timeout %.2f s, limits %.2f m/s %.2f rad/s; motion limits "
                "%.2f m/s %.2f rad/s, ramps %.2f m/s^2 %.2f rad/s^2; link alive %.2f s, reconnect after %.2f s, "
                "retry every %.2f s",
                s.driver.odometry.heading_source == HeadingSource::Gyro ? "gyro" : "encoders", s.driver.cmd_vel_timeout,
                s.driver.max_linear_speed, s.driver.max_angular_speed, m.max_linear_speed, m.max_angular_speed,
                m.linear_acceleration, m.angular_acceleration, s.link_timeout, s.reconnect_timeout, s.retry_period);
  return line;
}
}  // namespace kobuki_bridge
