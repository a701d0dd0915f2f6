#include "kobuki_bridge/kobuki_driver.h"

#include <algorithm>
#include <cmath>

#include "kobuki_bridge/velocity_command.h"

namespace kobuki_bridge
{
namespace
{
OdometryConfig withHeading(OdometryConfig config, HeadingSource source)
{
  config.heading_source = source;
  return config;
}

double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }
}  // namespace

KobukiDriver::KobukiDriver(const DriverConfig& config)
  : config_(config)
  , gyro_odometry_(withHeading(config.odometry, HeadingSource::Gyro))
  , encoder_odometry_(withHeading(config.odometry, HeadingSource::Encoder))
  , controller_(config.motion)
{
}

const DiffDriveOdometry& KobukiDriver::odometry() const
{
  return config_.odometry.heading_source == HeadingSource::Gyro ? gyro_odometry_ : encoder_odometry_;
}

std::optional<double> KobukiDriver::gyroHeading() const
{
  if (!have_gyro_)
    return std::nullopt;
  return gyro_odometry_.pose().theta;
}

void KobukiDriver::connected(double /*now*/)
{
  gyro_odometry_.resynchronise();
  encoder_odometry_.resynchronise();
  // The device behind the path may have changed: check its firmware again.
  firmware_state_ = FirmwareState::Unknown;
  last_version_request_.reset();
}

std::optional<MotionOutcome> KobukiDriver::disconnected(const std::string& reason)
{
  return cancelMotion("link lost: " + reason);
}

MotionOutcome KobukiDriver::outcome(const MotionOutput& out) const
{
  MotionOutcome o;
  o.succeeded = out.state == MotionState::Succeeded;
  o.message = controller_.message();
  o.progress = out.progress;
  return o;
}

std::optional<MotionOutcome> KobukiDriver::cancelMotion(const std::string& reason)
{
  if (!controller_.running())
    return std::nullopt;
  controller_.cancel(reason);
  motion_command_ = Twist2D();
  MotionOutput out = controller_.step(gyro_odometry_.pose(), gyro_odometry_.elapsed());
  return outcome(out);
}

std::optional<MotionOutcome> KobukiDriver::handleFeedback(const protocol::Feedback& feedback, double /*now*/)
{
  if (feedback.hardware_version)
    hardware_version_ = feedback.hardware_version;
  if (feedback.unique_id)
    unique_id_ = feedback.unique_id;
  if (feedback.firmware_version)
  {
    firmware_version_ = feedback.firmware_version;
    firmware_state_ =
        feedback.firmware_version->major == kSupportedFirmwareMajor ? FirmwareState::Accepted : FirmwareState::Refused;
  }
  if (feedback.inertial)
    gyro_rate_ = feedback.inertial->angle_rate * protocol::kInertialAngleUnit;

  if (feedback.basic_sensors && firmware_state_ != FirmwareState::Refused)
  {
    sensors_ = feedback.basic_sensors;
    hazards_ = Hazards::fromBasicSensors(*feedback.basic_sensors);
    OdometrySample sample;
    sample.timestamp = feedback.basic_sensors->timestamp;
    sample.left_encoder = feedback.basic_sensors->left_encoder;
    sample.right_encoder = feedback.basic_sensors->right_encoder;
    if (feedback.inertial)
    {
      sample.has_gyro = true;
      sample.gyro_angle = feedback.inertial->angle * protocol::kInertialAngleUnit;
      sample.gyro_rate = gyro_rate_;
      have_gyro_ = true;
    }
    gyro_odometry_.update(sample);
    encoder_odometry_.update(sample);
  }

  if (!controller_.running())
    return std::nullopt;
  if (firmware_state_ == FirmwareState::Refused)
    return cancelMotion("firmware refused");

  const MotionOutput out = controller_.step(gyro_odometry_.pose(), gyro_odometry_.elapsed());
  motion_remaining_ = out.remaining;
  if (out.state != MotionState::Running)
  {
    motion_command_ = Twist2D();
    return outcome(out);
  }
  bool limited = false;
  const Twist2D allowed = filterVelocity(out.command, hazards_, &limited);
  if (limited && (allowed.linear != out.command.linear || controller_.type() == MotionType::Rotate))
    return cancelMotion("stopped: " + hazards_.describe());
  motion_command_ = allowed;
  return std::nullopt;
}

bool KobukiDriver::setVelocity(const Twist2D& velocity, double now, std::string* reason)
{
  if (controller_.running())
  {
    if (reason)
      *reason = "a motion command is running; cancel it to use cmd_vel";
    return false;
  }
  if (!std::isfinite(velocity.linear) || !std::isfinite(velocity.angular))
  {
    if (reason)
      *reason = "velocity is not finite";
    requested_velocity_ = Twist2D();
    last_velocity_time_ = now;
    return false;
  }
  requested_velocity_.linear = clampAbs(velocity.linear, config_.max_linear_speed);
  requested_velocity_.angular = clampAbs(velocity.angular, config_.max_angular_speed);
  last_velocity_time_ = now;
  was_tripped_ = false;
  return true;
}

std::string KobukiDriver::motionRefusal(bool backwards_straight) const
{
  if (firmware_state_ == FirmwareState::Unknown)
    return "firmware version not reported yet";
  if (firmware_state_ == FirmwareState::Refused)
    return "firmware " + (firmware_version_ ? firmware_version_->toString() : std::string("?")) +
           " is not supported (major version must be 1)";
  if (controller_.running())
    return "another motion command is running";
  if (hazards_.wheel_drop || (hazards_.any() && !backwards_straight))
    return "refused: " + hazards_.describe();
  return std::string();
}

bool KobukiDriver::startStraight(double distance, std::string& error)
{
  error = motionRefusal(distance < 0.0);
  if (!error.empty())
    return false;
  if (!controller_.startStraight(distance, gyro_odometry_.pose(), gyro_odometry_.elapsed()))
  {
    error = controller_.message();
    return false;
  }
  motion_command_ = Twist2D();
  motion_remaining_ = distance;
  return true;
}

bool KobukiDriver::startRotate(double angle, RotationDirection direction, std::string& error)
{
  error = motionRefusal(false);
  if (!error.empty())
    return false;
  if (!controller_.startRotate(angle, direction, gyro_odometry_.pose(), gyro_odometry_.elapsed()))
  {
    error = controller_.message();
    return false;
  }
  motion_command_ = Twist2D();
  motion_remaining_ = direction == RotationDirection::CounterClockwise ? angle : -angle;
  return true;
}

bool KobukiDriver::watchdogTripped(double now) const
{
  return last_velocity_time_ && now - *last_velocity_time_ > config_.cmd_vel_timeout;
}

std::vector<uint8_t> KobukiDriver::commandPacket(double now)
{
  Twist2D want;
  CommandSource source = CommandSource::None;
  block_reason_.clear();
  if (controller_.running())
  {
    want = motion_command_;
    source = CommandSource::Motion;
  }
  else if (last_velocity_time_ && !watchdogTripped(now))
  {
    want = requested_velocity_;
    source = CommandSource::Velocity;
  }
  else if (last_velocity_time_ && !was_tripped_)
  {
    was_tripped_ = true;
    if (requested_velocity_.linear != 0.0 || requested_velocity_.angular != 0.0)
      ++watchdog_trips_;
  }

  Twist2D allowed = want;
  if (firmware_state_ != FirmwareState::Accepted)
  {
    allowed = Twist2D();
    block_reason_ = firmware_state_ == FirmwareState::Unknown ? "waiting for the firmware version"
                                                              : "unsupported firmware";
  }
  else
  {
    bool limited = false;
    allowed = filterVelocity(want, hazards_, &limited);
    if (limited)
      block_reason_ = hazards_.describe();
  }
  if (!block_reason_.empty() && (want.linear != 0.0 || want.angular != 0.0))
    source = CommandSource::Blocked;
  last_command_ = allowed;
  last_source_ = source;

  std::vector<uint8_t> payload;
  velocityToBaseControl(allowed.linear, allowed.angular, config_.odometry.wheel_base).serialise(payload);
  const bool versions_missing = firmware_state_ == FirmwareState::Unknown || !hardware_version_ || !unique_id_;
  if (versions_missing && (!last_version_request_ || now - *last_version_request_ >= config_.version_request_period ||
                           now < *last_version_request_))
  {
    protocol::RequestExtra request;
    request.flags = protocol::RequestExtra::kHardwareVersion | protocol::RequestExtra::kFirmwareVersion |
                    protocol::RequestExtra::kUniqueId;
    request.serialise(payload);
    last_version_request_ = now;
  }
  return protocol::buildPacket(payload);
}
}  // namespace kobuki_bridge
