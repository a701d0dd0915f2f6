#include "kobuki_bridge/safety.h"

#include <algorithm>

namespace kobuki_bridge {
Hazards Hazards::fromBasicSensors(const protocol::BasicSensors& sensors) {
  Hazards h;
  h.bumper = sensors.bumper != 0;
  h.cliff = sensors.cliff != 0;
  h.wheel_drop = sensors.wheel_drop != 0;
  return h;
}

std::string Hazards::describe() const {
  std::string text;
  auto add = [&text](const char* name) {
    if (!text.empty()) text += ", ";
    text += name;
  };
  if (bumper) add("bumper pressed");
  if (cliff) add("cliff detected");
  if (wheel_drop) add("wheel lifted");
  return text;
}

Twist2D filterVelocity(const Twist2D& requested, const Hazards& hazards, bool* limited) {
  Twist2D allowed = requested;
  if (hazards.wheel_drop) {
    allowed = Twist2D();
  } else if (hazards.bumper || hazards.cliff) {
    allowed.linear = std::min(0.0, requested.linear);
    allowed.angular = 0.0;
  }
  if (limited) *limited = allowed.linear != requested.linear || allowed.angular != requested.angular;
  return allowed;
}
}  // namespace kobuki_bridge
