// The thesis's motion commands: move straight by a distance, rotate in place by an angle (CW/CCW).
// Each is a P controller on position with a velocity ramp at the start, stepped with time and
// odometry (heading from the gyro when the odometry uses it). ROS-free and deterministic.
#pragma once

#include <cmath>
#include <string>

#include "kobuki_bridge/odometry.h"

namespace kobuki_bridge {
struct MotionConfig {
  double max_linear_speed = 0.4;          ///< [m/s]
  double max_angular_speed = 0.5 * M_PI;  ///< [rad/s]
  double linear_acceleration = 0.5;       ///< start ramp [m/s^2]
  double angular_acceleration = 2.0;      ///< start ramp [rad/s^2]
  double linear_gain = 1.5;               ///< P gain on the remaining distance [1/s]
  double angular_gain = 2.0;              ///< P gain on the remaining angle [1/s]
  double heading_gain = 3.0;              ///< P gain holding the start heading when straight [1/s]
  double max_heading_correction = 0.3;    ///< [rad/s]
  double min_linear_speed = 0.02;         ///< floor of the P output so the goal is reached [m/s]
  double min_angular_speed = 0.1;         ///< [rad/s]
  double distance_tolerance = 0.003;      ///< done when this close [m]
  double angle_tolerance = 0.0035;        ///< done when this close (0.2 deg) [rad]
  double timeout_factor = 3.0;            ///< abort after factor * nominal duration + margin [-]
  double timeout_margin = 5.0;            ///< [s]
  double max_distance = 5.0;              ///< longer straight goals are refused [m]
  double max_angle = 4.0 * M_PI;          ///< larger rotation goals are refused [rad]
  /// A running goal aborts once the base has travelled (straight: from the start point, in any
  /// direction) this much farther than the goal asked for: odometry, slip or a stuck command is wrong.
  double max_overshoot_distance = 0.1;  ///< [m]
  double max_overshoot_angle = 0.35;    ///< [rad]
  /// Used to keep every wheel within max_linear_speed when the heading correction turns the base [m].
  double wheel_base = kWheelBase;
};

enum class MotionType {
  None,
  Straight,
  Rotate,
};

enum class RotationDirection {
  CounterClockwise,  ///< positive yaw (REP-103)
  Clockwise,
};

enum class MotionState {
  Idle,
  Running,
  Succeeded,
  Aborted,  ///< timed out or cancelled; see MotionController::message()
};

struct MotionOutput {
  Twist2D command;  ///< velocity to send [m/s, rad/s]
  MotionState state = MotionState::Idle;
  double remaining = 0.0;  ///< signed distance [m] or angle [rad] still to go
  double progress = 0.0;   ///< signed distance [m] or angle [rad] done so far
};

class MotionController {
 public:
  explicit MotionController(const MotionConfig& config = MotionConfig());

  /// Validates a config; returns an empty string or what is wrong.
  static std::string validate(const MotionConfig& config);

  /// Starts driving distance [m] (negative = backwards) along the current heading. pose from
  /// odometry, time [s] on any monotonic clock used consistently with step().
  /// Returns false (and sets message()) for a non-finite distance or one beyond max_distance.
  bool startStraight(double distance, const Pose2D& pose, double time);
  /// Starts rotating in place by angle [rad, in [0, max_angle]] in the given direction.
  bool startRotate(double angle, RotationDirection direction, const Pose2D& pose, double time);
  /// Stops the running motion; state becomes Aborted with reason.
  void cancel(const std::string& reason);

  /// One control step with the latest odometry pose at time [s]; returns the velocity to send.
  /// No wheel of the returned command exceeds max_linear_speed: the heading correction takes its
  /// share of the wheel speed from the forward speed, not on top of it.
  MotionOutput step(const Pose2D& pose, double time);

  MotionState state() const { return state_; }
  MotionType type() const { return type_; }
  bool running() const { return state_ == MotionState::Running; }
  const std::string& message() const { return message_; }
  double target() const { return target_; }
  const MotionConfig& config() const { return config_; }

 private:
  MotionOutput output(const Twist2D& command) const;

  MotionConfig config_;
  MotionType type_ = MotionType::None;
  MotionState state_ = MotionState::Idle;
  std::string message_;
  Pose2D start_;
  double start_time_ = 0.0;
  double time_limit_ = 0.0;  ///< [s] after start
  double target_ = 0.0;      ///< signed [m] or [rad]
  double progress_ = 0.0;    ///< signed [m] or [rad]
  double last_theta_ = 0.0;  ///< for accumulating rotation across the +-pi wrap [rad]
};
}  // namespace kobuki_bridge
