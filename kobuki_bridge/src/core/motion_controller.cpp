#include "kobuki_bridge/motion_controller.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kobuki_bridge
{
namespace
{
double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }

// P law with a floor and a ceiling, signed like error: the base must not creep to a stop short
// of the goal, nor exceed the limit.
double proportional(double error, double gain, double floor, double ceiling)
{
  const double magnitude = std::min(ceiling, std::max(floor, gain * std::fabs(error)));
  return std::copysign(magnitude, error);
}
}  // namespace

MotionController::MotionController(const MotionConfig& config) : config_(config) {}

std::string MotionController::validate(const MotionConfig& c)
{
  std::ostringstream problems;
  auto positive = [&problems](const char* name, double value) {
    if (!(value > 0.0) || !std::isfinite(value))
      problems << name << " must be > 0 (is " << value << "); ";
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
  if (c.min_linear_speed < 0.0 || c.min_linear_speed > c.max_linear_speed)
    problems << "min_linear_speed must be within [0, max_linear_speed]; ";
  if (c.min_angular_speed < 0.0 || c.min_angular_speed > c.max_angular_speed)
    problems << "min_angular_speed must be within [0, max_angular_speed]; ";
  if (c.heading_gain < 0.0 || c.max_heading_correction < 0.0)
    problems << "heading_gain and max_heading_correction must be >= 0; ";
  return problems.str();
}

bool MotionController::startStraight(double distance, const Pose2D& pose, double time)
{
  if (!std::isfinite(distance))
  {
    message_ = "distance is not finite";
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

bool MotionController::startRotate(double angle, RotationDirection direction, const Pose2D& pose, double time)
{
  if (!std::isfinite(angle) || angle < 0.0)
  {
    message_ = "angle must be finite and >= 0 (the direction gives the sign)";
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
  const double nominal = angle / config_.max_angular_speed +
                         config_.max_angular_speed / config_.angular_acceleration + 1.0 / config_.angular_gain;
  time_limit_ = config_.timeout_factor * nominal + config_.timeout_margin;
  return true;
}

void MotionController::cancel(const std::string& reason)
{
  if (state_ != MotionState::Running)
    return;
  state_ = MotionState::Aborted;
  message_ = reason;
}

MotionOutput MotionController::output(const Twist2D& command) const
{
  MotionOutput out;
  out.command = command;
  out.state = state_;
  out.progress = progress_;
  out.remaining = target_ - progress_;
  return out;
}

MotionOutput MotionController::step(const Pose2D& pose, double time)
{
  if (state_ != MotionState::Running)
    return output(Twist2D());

  const double elapsed = std::max(0.0, time - start_time_);
  if (type_ == MotionType::Straight)
  {
    // Progress is the displacement projected onto the start heading, so an overshoot is negative
    // remaining distance and the base backs up to the goal.
    progress_ = (pose.x - start_.x) * std::cos(start_.theta) + (pose.y - start_.y) * std::sin(start_.theta);
  }
  else
  {
    progress_ += normalizeAngle(pose.theta - last_theta_);
  }
  last_theta_ = pose.theta;
  const double remaining = target_ - progress_;

  const bool straight = type_ == MotionType::Straight;
  if (std::fabs(remaining) <= (straight ? config_.distance_tolerance : config_.angle_tolerance))
  {
    state_ = MotionState::Succeeded;
    message_ = "reached";
    return output(Twist2D());
  }
  if (elapsed > time_limit_)
  {
    state_ = MotionState::Aborted;
    std::ostringstream text;
    text << "timed out after " << elapsed << " s with " << remaining << (straight ? " m" : " rad") << " to go";
    message_ = text.str();
    return output(Twist2D());
  }

  Twist2D command;
  if (straight)
  {
    const double ramp = std::max(config_.min_linear_speed, config_.linear_acceleration * elapsed);
    const double ceiling = std::min(config_.max_linear_speed, ramp);
    command.linear = proportional(remaining, config_.linear_gain, std::min(config_.min_linear_speed, ceiling), ceiling);
    command.angular = clampAbs(config_.heading_gain * normalizeAngle(start_.theta - pose.theta),
                               config_.max_heading_correction);
  }
  else
  {
    const double ramp = std::max(config_.min_angular_speed, config_.angular_acceleration * elapsed);
    const double ceiling = std::min(config_.max_angular_speed, ramp);
    command.angular =
        proportional(remaining, config_.angular_gain, std::min(config_.min_angular_speed, ceiling), ceiling);
  }
  return output(command);
}
}  // namespace kobuki_bridge
