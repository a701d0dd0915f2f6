#include "kobuki_bridge/motion_controller.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kobuki_bridge {
namespace {
double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }

// P law with a floor and a ceiling, signed like error: the base must not creep to a stop short
// of the goal, nor exceed the limit.
double proportional(double error, double gain, double floor, double ceiling) {
  const double magnitude = std::min(ceiling, std::max(floor, gain * std::fabs(error)));
  return std::copysign(magnitude, error);
}
}  // namespace

MotionController::MotionController(const MotionConfig& config) : config_(config) {}

std::string MotionController::validate(const MotionConfig& c) {
  std::ostringstream problems;
  auto positive = [&problems](const char* name, double value) {
    if (!(value > 0.0) || !std::isfinite(value))
      problems << "motion/" << name << " must be finite and > 0 (is " << value << "); ";
  };
  auto non_negative = [&problems](const char* name, double value) {
    if (!(value >= 0.0) || !std::isfinite(value))
      problems << "motion/" << name << " must be finite and >= 0 (is " << value << "); ";
  };
  positive("max_linear_speed", c.max_linear_speed);
  positive("max_angular_speed", c.max_angular_speed);
  positive("linear_acceleration", c.linear_acceleration);
  positive("angular_acceleration", c.angular_acceleration);
  positive("linear_gain", c.linear_gain);
  positive("angular_gain", c.angular_gain);
  positive("distance_tolerance", c.distance_tolerance);
  positive("angle_tolerance", c.angle_tolerance);
  positive("timeout_factor", c.timeout_factor);
  positive("max_distance", c.max_distance);
  positive("max_angle", c.max_angle);
  positive("max_overshoot_distance", c.max_overshoot_distance);
  positive("max_overshoot_angle", c.max_overshoot_angle);
  if (!(c.wheel_base > 0.0) || !std::isfinite(c.wheel_base))
    problems << "robot/wheel_base must be finite and > 0 (is " << c.wheel_base << "); ";
  non_negative("timeout_margin", c.timeout_margin);
  non_negative("heading_gain", c.heading_gain);
  non_negative("max_heading_correction", c.max_heading_correction);
  non_negative("min_linear_speed", c.min_linear_speed);
  non_negative("min_angular_speed", c.min_angular_speed);
  if (c.max_linear_speed > kMaxLinearSpeed)
    problems << "motion/max_linear_speed must be <= " << kMaxLinearSpeed << " m/s, the base's limit (is "
             << c.max_linear_speed << "); ";
  if (c.min_linear_speed > c.max_linear_speed) problems << "motion/min_linear_speed must be <= max_linear_speed; ";
  if (c.min_angular_speed > c.max_angular_speed) problems << "motion/min_angular_speed must be <= max_angular_speed; ";
  // The correction alone must leave the wheels room to drive forward.
  if (c.max_heading_correction * c.wheel_base / 2.0 >= c.max_linear_speed)
    problems << "motion/max_heading_correction * wheel_base / 2 must be < max_linear_speed; ";
  return problems.str();
}

bool MotionController::startStraight(double distance, const Pose2D& pose, double time) {
  if (!std::isfinite(distance)) {
    message_ = "distance is not finite";
    return false;
  }
  if (std::fabs(distance) > config_.max_distance) {
    std::ostringstream text;
    text << "distance " << distance << " m exceeds motion/max_distance (" << config_.max_distance << " m)";
    message_ = text.str();
    return false;
  }
  type_ = MotionType::Straight;
  state_ = MotionState::Running;
  message_.clear();
  start_ = pose;
  start_time_ = time;
  target_ = distance;
  progress_ = 0.0;
  last_theta_ = pose.theta;
  const double nominal = std::fabs(distance) / config_.max_linear_speed +
                         config_.max_linear_speed / config_.linear_acceleration + 1.0 / config_.linear_gain;
  time_limit_ = config_.timeout_factor * nominal + config_.timeout_margin;
  return true;
}

bool MotionController::startRotate(double angle, RotationDirection direction, const Pose2D& pose, double time) {
  if (!std::isfinite(angle) || angle < 0.0) {
    message_ = "angle must be finite and >= 0 (the direction gives the sign)";
    return false;
  }
  if (angle > config_.max_angle) {
    std::ostringstream text;
    text << "angle " << angle << " rad exceeds motion/max_angle (" << config_.max_angle << " rad)";
    message_ = text.str();
    return false;
  }
  type_ = MotionType::Rotate;
  state_ = MotionState::Running;
  message_.clear();
  start_ = pose;
  start_time_ = time;
  target_ = direction == RotationDirection::CounterClockwise ? angle : -angle;
  progress_ = 0.0;
  last_theta_ = pose.theta;
  const double nominal = angle / config_.max_angular_speed + config_.max_angular_speed / config_.angular_acceleration +
                         1.0 / config_.angular_gain;
  time_limit_ = config_.timeout_factor * nominal + config_.timeout_margin;
  return true;
}

void MotionController::cancel(const std::string& reason) {
  if (state_ != MotionState::Running) return;
  state_ = MotionState::Aborted;
  message_ = reason;
}

MotionOutput MotionController::output(const Twist2D& command) const {
  MotionOutput out;
  out.command = command;
  out.state = state_;
  out.progress = progress_;
  out.remaining = target_ - progress_;
  return out;
}

MotionOutput MotionController::step(const Pose2D& pose, double time) {
  if (state_ != MotionState::Running) return output(Twist2D());

  const double elapsed = std::max(0.0, time - start_time_);
  if (type_ == MotionType::Straight) {
    // Progress is the displacement projected onto the start heading, so an overshoot is negative
    // remaining distance and the base backs up to the goal.
    progress_ = (pose.x - start_.x) * std::cos(start_.theta) + (pose.y - start_.y) * std::sin(start_.theta);
  } else {
    progress_ += normalizeAngle(pose.theta - last_theta_);
  }
  last_theta_ = pose.theta;
  const double remaining = target_ - progress_;

  const bool straight = type_ == MotionType::Straight;
  if (std::fabs(remaining) <= (straight ? config_.distance_tolerance : config_.angle_tolerance)) {
    state_ = MotionState::Succeeded;
    message_ = "reached";
    return output(Twist2D());
  }
  // Travel beyond the goal by more than the allowance means the odometry or the command is wrong: stop
  // rather than trust either further. Straight travel counts in any direction (sideways drift too).
  const double travelled = straight ? std::hypot(pose.x - start_.x, pose.y - start_.y) : std::fabs(progress_);
  const double allowed = std::fabs(target_) + (straight ? config_.max_overshoot_distance : config_.max_overshoot_angle);
  if (!(travelled <= allowed)) {
    state_ = MotionState::Aborted;
    std::ostringstream text;
    text << "travelled " << travelled << (straight ? " m" : " rad") << ", more than the goal " << std::fabs(target_)
         << " plus the allowed overshoot";
    message_ = text.str();
    return output(Twist2D());
  }
  if (elapsed > time_limit_) {
    state_ = MotionState::Aborted;
    std::ostringstream text;
    text << "timed out after " << elapsed << " s with " << remaining << (straight ? " m" : " rad") << " to go";
    message_ = text.str();
    return output(Twist2D());
  }

  Twist2D command;
  if (straight) {
    const double ramp = std::max(config_.min_linear_speed, config_.linear_acceleration * elapsed);
    const double ceiling = std::min(config_.max_linear_speed, ramp);
    command.angular =
        clampAbs(config_.heading_gain * normalizeAngle(start_.theta - pose.theta), config_.max_heading_correction);
    // The outer wheel runs at |v| + |omega| * b / 2: the correction's share comes off the forward speed.
    const double wheel_room = config_.max_linear_speed - std::fabs(command.angular) * config_.wheel_base / 2.0;
    const double linear_ceiling = std::max(0.0, std::min(ceiling, wheel_room));
    command.linear = proportional(remaining, config_.linear_gain, std::min(config_.min_linear_speed, linear_ceiling),
                                  linear_ceiling);
  } else {
    const double ramp = std::max(config_.min_angular_speed, config_.angular_acceleration * elapsed);
    const double ceiling = std::min(config_.max_angular_speed, ramp);
    const double wheel_ceiling = config_.max_linear_speed / (config_.wheel_base / 2.0);
    const double angular_ceiling = std::min(ceiling, wheel_ceiling);
    command.angular = proportional(remaining, config_.angular_gain,
                                   std::min(config_.min_angular_speed, angular_ceiling), angular_ceiling);
  }
  return output(command);
}
}  // namespace kobuki_bridge
