// Hazards reported by the base and what motion they still allow.
#pragma once

#include <string>

#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/payloads.h"

namespace kobuki_bridge {
struct Hazards {
  bool bumper = false;      ///< any bumper pressed
  bool cliff = false;       ///< any cliff sensor sees no floor
  bool wheel_drop = false;  ///< a wheel is lifted

  static Hazards fromBasicSensors(const protocol::BasicSensors& sensors);
  bool any() const { return bumper || cliff || wheel_drop; }
  /// "bumper, cliff" etc.; empty when clear.
  std::string describe() const;
  bool operator==(const Hazards& o) const {
    return bumper == o.bumper && cliff == o.cliff && wheel_drop == o.wheel_drop;
  }
};

/// Limits a requested velocity [m/s, rad/s] to what the hazards allow: a lifted wheel allows
/// nothing; a bumper hit or a cliff allows only straight reverse (backing away), never forward
/// motion or turning into it. Sets *limited when the request was changed.
Twist2D filterVelocity(const Twist2D& requested, const Hazards& hazards, bool* limited = nullptr);
}  // namespace kobuki_bridge
