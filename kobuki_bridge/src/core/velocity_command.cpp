#include "kobuki_bridge/velocity_command.h"

#include <cmath>
#include <cstdint>
#include <limits>

namespace kobuki_bridge {
namespace {
// Below this the angular speed counts as zero [rad/s].
constexpr double kOmegaEpsilon = 1e-4;
// Below this the linear speed counts as zero [m/s].
constexpr double kSpeedEpsilon = 1e-4;
// Guards truncation against binary rounding (0.29 * 1000 = 289.99999...) [mm or mm/s].
constexpr double kTruncationTolerance = 1e-6;

int16_t truncateToInt16(double value) {
  const double t = std::trunc(value + std::copysign(kTruncationTolerance, value));
  if (!std::isfinite(t)) return 0;
  if (t > std::numeric_limits<int16_t>::max()) return std::numeric_limits<int16_t>::max();
  if (t < std::numeric_limits<int16_t>::min()) return std::numeric_limits<int16_t>::min();
  return static_cast<int16_t>(t);
}
}  // namespace

double fastestWheelSpeed(const Twist2D& velocity, double wheel_base) {
  return std::fabs(velocity.linear) + std::fabs(velocity.angular) * wheel_base / 2.0;
}

Twist2D limitWheelSpeed(const Twist2D& velocity, double max_wheel_speed, double wheel_base) {
  const double fastest = fastestWheelSpeed(velocity, wheel_base);
  if (!std::isfinite(fastest) || !(max_wheel_speed > 0.0)) return Twist2D();
  if (fastest <= max_wheel_speed) return velocity;
  const double scale = max_wheel_speed / fastest;
  Twist2D limited;
  limited.linear = velocity.linear * scale;
  limited.angular = velocity.angular * scale;
  return limited;
}

protocol::BaseControl velocityToBaseControl(double v, double omega, double wheel_base) {
  protocol::BaseControl command;
  if (!std::isfinite(v) || !std::isfinite(omega)) return command;  // stop
  if (std::fabs(omega) < kOmegaEpsilon) {
    command.speed = truncateToInt16(v * 1000.0);
    command.radius = 0;
    return command;
  }
  const double radius = v / omega;  // [m]
  if (std::fabs(v) < kSpeedEpsilon || std::fabs(radius) <= 0.001) {
    command.speed = truncateToInt16(wheel_base * omega / 2.0 * 1000.0);
    command.radius = 1;
    return command;
  }
  const double radius_mm = radius * 1000.0;
  if (std::fabs(radius_mm) > std::numeric_limits<int16_t>::max()) {
    command.speed = truncateToInt16(v * 1000.0);
    command.radius = 0;
    return command;
  }
  // The outer wheel is the right one when turning left (radius > 0), the left one otherwise.
  const double outer =
      radius > 0.0 ? v * (radius + wheel_base / 2.0) / radius : v * (radius - wheel_base / 2.0) / radius;
  command.speed = truncateToInt16(outer * 1000.0);
  command.radius = truncateToInt16(radius_mm);
  return command;
}

WheelSpeeds baseControlToWheelSpeeds(const protocol::BaseControl& command, double wheel_base) {
  WheelSpeeds wheels;
  const double speed = command.speed / 1000.0;  // [m/s]
  if (command.radius == 0) {
    wheels.left = wheels.right = speed;
    return wheels;
  }
  if (command.radius == 1) {
    wheels.right = speed;
    wheels.left = -speed;
    return wheels;
  }
  const double radius = command.radius / 1000.0;  // [m]
  const double half = wheel_base / 2.0;
  if (radius > 0.0) {
    const double omega = speed / (radius + half);
    wheels.right = speed;
    wheels.left = omega * (radius - half);
  } else {
    const double omega = speed / (radius - half);
    wheels.left = speed;
    wheels.right = omega * (radius + half);
  }
  return wheels;
}
}  // namespace kobuki_bridge
