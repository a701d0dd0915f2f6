// Body velocity <-> Kobuki base control (speed, radius) and wheel speeds.
#pragma once

#include "kobuki_bridge/constants.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/payloads.h"

namespace kobuki_bridge {
/// Ground speed of each wheel [m/s].
struct WheelSpeeds {
  double left = 0.0;
  double right = 0.0;
};

/// The faster wheel's ground speed [m/s] of a body velocity: |v| + |omega| * wheel_base / 2.
double fastestWheelSpeed(const Twist2D& velocity, double wheel_base = kWheelBase);

/// Scales a body velocity down (both components by the same factor, so the path's curvature is kept)
/// until neither wheel exceeds max_wheel_speed [m/s]; non-finite input gives a stop.
Twist2D limitWheelSpeed(const Twist2D& velocity, double max_wheel_speed, double wheel_base = kWheelBase);

/// Converts a body velocity (v [m/s] forward, omega [rad/s] counter-clockwise) into the base
/// control command: |omega| ~ 0 -> radius 0, speed v; v ~ 0 or |v/omega| <= 1 mm -> radius 1,
/// speed = wheel_base [m] * omega / 2; otherwise radius = v/omega and the outer wheel's speed.
/// Values are truncated toward zero to whole mm/s and mm, as the firmware examples do, and
/// saturated to the int16 range (a radius beyond it drives straight).
protocol::BaseControl velocityToBaseControl(double v, double omega, double wheel_base = kWheelBase);

/// Inverse used by the simulator: the wheel ground speeds [m/s] a base control command asks for.
WheelSpeeds baseControlToWheelSpeeds(const protocol::BaseControl& command, double wheel_base = kWheelBase);
}  // namespace kobuki_bridge
