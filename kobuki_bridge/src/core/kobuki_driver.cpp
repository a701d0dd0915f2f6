#include "kobuki_bridge/kobuki_driver.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "kobuki_bridge/velocity_command.h"

namespace kobuki_bridge {
namespace {
OdometryConfig withHeading(OdometryConfig config, HeadingSource source) {
  config.heading_source = source;
  return config;
}

double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }

std::string validateOdometry(const OdometryConfig& o) {
  std::ostringstream problems;
  auto positive = [&problems](const char* name, double value) {
    if (!(value > 0.0) || !std::isfinite(value)) problems << name << " must be finite and > 0 (is " << value << "); ";
  };
  positive("robot/wheel_base", o.wheel_base);
  positive("robot/wheel_radius", o.wheel_radius);
  positive("robot/ticks_per_wheel_revolution", o.ticks_per_wheel_revolution);
  positive("odometry/max_plausible_wheel_speed", o.max_plausible_wheel_speed);
  positive("odometry/max_plausible_angular_speed", o.max_plausible_angular_speed);
  positive("odometry/max_sample_gap", o.max_sample_gap);
  return problems.str();
}

// Odometry must never be NaN: with an invalid geometry it falls back to the Kobuki's (driving is refused).
OdometryConfig usableOdometry(const OdometryConfig& configured) {
  if (validateOdometry(configured).empty()) return configured;
  OdometryConfig fallback;
  fallback.heading_source = configured.heading_source;
  return fallback;
}

bool isZero(const Twist2D& t) { return t.linear == 0.0 && t.angular == 0.0; }

// The motion controller keeps its wheels within its limit on the robot's wheel base.
DriverConfig synchronised(DriverConfig config) {
  config.motion.wheel_base = config.odometry.wheel_base;
  return config;
}
}  // namespace

std::string validate(const DriverConfig& c) {
  std::ostringstream problems;
  auto within = [&problems](const char* name, double value, double limit, const char* unit) {
    if (!(value > 0.0) || !std::isfinite(value) || value > limit)
      problems << name << " must be finite, > 0 and <= " << limit << " " << unit << " (is " << value << "); ";
  };
  within("cmd_vel/timeout", c.cmd_vel_timeout, kMaxCommandTimeout, "s");
  within("cmd_vel/max_linear_speed", c.max_linear_speed, kMaxLinearSpeed, "m/s");
  // Turning in place faster than this would need a wheel faster than the base's limit.
  within("cmd_vel/max_angular_speed", c.max_angular_speed, 2.0 * kMaxLinearSpeed / c.odometry.wheel_base, "rad/s");
  within("sensor_timeout", c.sensor_timeout, c.cmd_vel_timeout, "s (cmd_vel/timeout)");
  within("version_request_period", c.version_request_period, 60.0, "s");
  MotionConfig motion = c.motion;
  motion.wheel_base = c.odometry.wheel_base;  // as the driver uses it
  problems << validateOdometry(c.odometry) << MotionController::validate(motion);
  std::string text = problems.str();
  if (text.size() >= 2 && text.compare(text.size() - 2, 2, "; ") == 0) text.resize(text.size() - 2);
  return text;
}

KobukiDriver::KobukiDriver(const DriverConfig& config)
    : config_(synchronised(config)),
      config_error_(validate(config)),
      gyro_odometry_(withHeading(usableOdometry(config.odometry), HeadingSource::Gyro)),
      encoder_odometry_(withHeading(usableOdometry(config.odometry), HeadingSource::Encoder)),
      controller_(config_.motion) {}

std::vector<uint8_t> KobukiDriver::stopPacket() {
  std::vector<uint8_t> payload;
  protocol::BaseControl().serialise(payload);
  return protocol::buildPacket(payload);
}

bool KobukiDriver::sensorsStale(double now) const {
  // A clock behind any packet's arrival went backwards: nothing is fresh then.
  return !last_fresh_sensors_ || now < *last_fresh_sensors_ || (last_sensors_ && now < *last_sensors_) ||
         now - *last_fresh_sensors_ > config_.sensor_timeout;
}

std::optional<MotionOutcome> KobukiDriver::checkTimeouts(double now) {
  if (!controller_.running() || !sensorsStale(now)) return std::nullopt;
  std::ostringstream text;
  text << "sensor data stale: no basic sensors with a moving firmware timestamp for more than "
       << config_.sensor_timeout << " s";
  return cancelMotion(text.str());
}

const DiffDriveOdometry& KobukiDriver::odometry() const {
  return config_.odometry.heading_source == HeadingSource::Gyro ? gyro_odometry_ : encoder_odometry_;
}

std::optional<double> KobukiDriver::gyroHeading() const {
  if (!have_gyro_) return std::nullopt;
  return gyro_odometry_.pose().theta;
}

void KobukiDriver::connected(double /*now*/) {
  gyro_odometry_.resynchronise();
  encoder_odometry_.resynchronise();
  // Sensor data of the previous link says nothing about the base now.
  last_sensor_timestamp_.reset();
  last_fresh_sensors_.reset();
  last_sensors_.reset();
  // The device behind the path may have changed: check its firmware again.
  firmware_state_ = FirmwareState::Unknown;
  last_version_request_.reset();
}

std::optional<MotionOutcome> KobukiDriver::disconnected(const std::string& reason) {
  // Without a link there is no fresh data: nothing may drive on what came before.
  last_sensor_timestamp_.reset();
  last_fresh_sensors_.reset();
  last_sensors_.reset();
  return cancelMotion("link lost: " + reason);
}

MotionOutcome KobukiDriver::outcome(const MotionOutput& out) const {
  MotionOutcome o;
  o.succeeded = out.state == MotionState::Succeeded;
  o.message = controller_.message();
  o.progress = out.progress;
  return o;
}

std::optional<MotionOutcome> KobukiDriver::cancelMotion(const std::string& reason) {
  if (!controller_.running()) return std::nullopt;
  controller_.cancel(reason);
  motion_command_ = Twist2D();
  MotionOutput out = controller_.step(gyro_odometry_.pose(), gyro_odometry_.elapsed());
  return outcome(out);
}

std::optional<MotionOutcome> KobukiDriver::handleFeedback(const protocol::Feedback& feedback, double now) {
  if (feedback.hardware_version) hardware_version_ = feedback.hardware_version;
  if (feedback.unique_id) unique_id_ = feedback.unique_id;
  if (feedback.firmware_version) {
    firmware_version_ = feedback.firmware_version;
    firmware_state_ =
        feedback.firmware_version->major == kSupportedFirmwareMajor ? FirmwareState::Accepted : FirmwareState::Refused;
  }
  if (feedback.inertial) gyro_rate_ = feedback.inertial->angle_rate * protocol::kInertialAngleUnit;

  if (feedback.basic_sensors && firmware_state_ != FirmwareState::Refused) {
    sensors_ = feedback.basic_sensors;
    hazards_ = Hazards::fromBasicSensors(*feedback.basic_sensors);
    // A firmware clock that does not move is a stuck firmware (or a replayed packet): its data is not fresh.
    if (!last_sensor_timestamp_ || feedback.basic_sensors->timestamp != *last_sensor_timestamp_)
      last_fresh_sensors_ = now;
    last_sensor_timestamp_ = feedback.basic_sensors->timestamp;
    last_sensors_ = now;
    OdometrySample sample;
    sample.timestamp = feedback.basic_sensors->timestamp;
    sample.left_encoder = feedback.basic_sensors->left_encoder;
    sample.right_encoder = feedback.basic_sensors->right_encoder;
    if (feedback.inertial) {
      sample.has_gyro = true;
      sample.gyro_angle = feedback.inertial->angle * protocol::kInertialAngleUnit;
      sample.gyro_rate = gyro_rate_;
      have_gyro_ = true;
    }
    gyro_odometry_.update(sample);
    encoder_odometry_.update(sample);
  }

  if (!controller_.running()) return std::nullopt;
  if (firmware_state_ == FirmwareState::Refused) return cancelMotion("firmware refused");
  if (auto stale = checkTimeouts(now)) return stale;

  const MotionOutput out = controller_.step(gyro_odometry_.pose(), gyro_odometry_.elapsed());
  motion_remaining_ = out.remaining;
  if (out.state != MotionState::Running) {
    motion_command_ = Twist2D();
    return outcome(out);
  }
  // A hazard aborts the goal whatever it asks for at this step (a zero step, at the start of the ramp, must
  // not let it survive to resume later). Backing straight away from a bumper or a cliff is the exception,
  // as for cmd_vel; the filter then removes the heading correction (no turning into the obstacle).
  const bool backing_away = controller_.type() == MotionType::Straight && controller_.target() < 0.0;
  if (hazards_.wheel_drop || (hazards_.any() && !backing_away)) return cancelMotion("stopped: " + hazards_.describe());
  motion_command_ = filterVelocity(out.command, hazards_);
  return std::nullopt;
}

bool KobukiDriver::setVelocity(const Twist2D& velocity, double now, std::string* reason) {
  if (!config_error_.empty()) {
    if (reason) *reason = "parameters refused, the base is held still: " + config_error_;
    return false;
  }
  if (controller_.running()) {
    if (reason) *reason = "a motion command is running; cancel it to use cmd_vel";
    return false;
  }
  if (!std::isfinite(velocity.linear) || !std::isfinite(velocity.angular)) {
    if (reason) *reason = "velocity is not finite";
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

std::string KobukiDriver::motionRefusal(bool backwards_straight) const {
  if (!config_error_.empty()) return "parameters refused, the base is held still: " + config_error_;
  if (firmware_state_ == FirmwareState::Unknown) return "firmware version not reported yet";
  if (firmware_state_ == FirmwareState::Refused)
    return "firmware " + (firmware_version_ ? firmware_version_->toString() : std::string("?")) +
           " is not supported (major version must be 1)";
  if (controller_.running()) return "another motion command is running";
  if (!last_fresh_sensors_) return "no sensor data yet";
  if (hazards_.wheel_drop || (hazards_.any() && !backwards_straight)) return "refused: " + hazards_.describe();
  return std::string();
}

bool KobukiDriver::startStraight(double distance, std::string& error) {
  error = motionRefusal(distance < 0.0);
  if (!error.empty()) return false;
  if (!controller_.startStraight(distance, gyro_odometry_.pose(), gyro_odometry_.elapsed())) {
    error = controller_.message();
    return false;
  }
  motion_command_ = Twist2D();
  motion_remaining_ = distance;
  return true;
}

bool KobukiDriver::startRotate(double angle, RotationDirection direction, std::string& error) {
  error = motionRefusal(false);
  if (!error.empty()) return false;
  if (!controller_.startRotate(angle, direction, gyro_odometry_.pose(), gyro_odometry_.elapsed())) {
    error = controller_.message();
    return false;
  }
  motion_command_ = Twist2D();
  motion_remaining_ = direction == RotationDirection::CounterClockwise ? angle : -angle;
  return true;
}

bool KobukiDriver::watchdogTripped(double now) const {
  // now before the last command (the clock went backwards) is a timeout too: never keep driving on it.
  return last_velocity_time_ && (now < *last_velocity_time_ || now - *last_velocity_time_ > config_.cmd_vel_timeout);
}

std::vector<uint8_t> KobukiDriver::commandPacket(double now) {
  Twist2D want;
  CommandSource source = CommandSource::None;
  block_reason_.clear();
  if (controller_.running()) {
    want = motion_command_;
    source = CommandSource::Motion;
  } else if (last_velocity_time_ && !watchdogTripped(now)) {
    want = requested_velocity_;
    source = CommandSource::Velocity;
  } else if (last_velocity_time_ && !was_tripped_) {
    was_tripped_ = true;
    if (requested_velocity_.linear != 0.0 || requested_velocity_.angular != 0.0) ++watchdog_trips_;
  }

  Twist2D allowed = want;
  if (!config_error_.empty()) {
    allowed = Twist2D();
    block_reason_ = "parameters refused";
  } else if (firmware_state_ != FirmwareState::Accepted) {
    allowed = Twist2D();
    block_reason_ =
        firmware_state_ == FirmwareState::Unknown ? "waiting for the firmware version" : "unsupported firmware";
  } else if (sensorsStale(now)) {
    // Hazard flags this old may hide a bumper or a cliff.
    allowed = Twist2D();
    block_reason_ = "sensor data stale";
  } else {
    bool limited = false;
    allowed = filterVelocity(want, hazards_, &limited);
    if (limited) block_reason_ = hazards_.describe();
    // Last line for both sources: no wheel above the source's limit.
    const double wheel_limit =
        source == CommandSource::Motion ? config_.motion.max_linear_speed : config_.max_linear_speed;
    allowed = limitWheelSpeed(allowed, wheel_limit, config_.odometry.wheel_base);
  }
  if (!block_reason_.empty() && !isZero(want)) source = CommandSource::Blocked;
  last_command_ = allowed;
  last_source_ = source;

  std::vector<uint8_t> payload;
  velocityToBaseControl(allowed.linear, allowed.angular, config_.odometry.wheel_base).serialise(payload);
  const bool versions_missing = firmware_state_ == FirmwareState::Unknown || !hardware_version_ || !unique_id_;
  if (versions_missing && (!last_version_request_ || now - *last_version_request_ >= config_.version_request_period ||
                           now < *last_version_request_)) {
    protocol::RequestExtra request;
    request.flags = protocol::RequestExtra::kHardwareVersion | protocol::RequestExtra::kFirmwareVersion |
                    protocol::RequestExtra::kUniqueId;
    request.serialise(payload);
    last_version_request_ = now;
  }
  return protocol::buildPacket(payload);
}
}  // namespace kobuki_bridge
