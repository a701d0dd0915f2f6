// The bridge's logic without ROS or I/O: feedback in, odometry, hazards, firmware check, command
// watchdog and motion commands, and the command packet to send back after each feedback packet.
// The nodelet only moves bytes and messages; this class decides. Not thread-safe.
//
// Time: every `now` is host time in seconds on a steady (monotonic) clock, never ROS time, so a clock
// step, a restarted simulation or a looping bag cannot disable the watchdogs. Time going backwards
// anyway (a caller's bug) counts as a timeout, never as fresh.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "kobuki_bridge/motion_controller.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/packet.h"
#include "kobuki_bridge/safety.h"

namespace kobuki_bridge {
struct DriverConfig {
  OdometryConfig odometry;  ///< heading_source selects what odometry() reports
  MotionConfig motion;
  double cmd_vel_timeout = 0.6;               ///< stop without a command for this long [s]
  double max_linear_speed = kMaxLinearSpeed;  ///< cmd_vel clamp, also the limit of each wheel [m/s]
  double max_angular_speed = 1.9;             ///< cmd_vel clamp, below the gyro's 110 deg/s [rad/s]
  double version_request_period = 0.5;        ///< re-ask for versions this often [s]
  /// Without a fresh basic-sensors sub-payload (one whose firmware timestamp moved) for this long, the
  /// hazard flags and odometry are stale: the base is stopped and a motion command aborts [s].
  double sensor_timeout = 0.2;
};

/// Longest accepted cmd_vel/timeout [s]: a longer one is a disabled watchdog in all but name.
constexpr double kMaxCommandTimeout = 5.0;

/// Checks every limit of a configuration; returns an empty string or every problem, each naming its
/// parameter ("cmd_vel/max_linear_speed must be ..."). Negative, zero and non-finite limits are problems.
std::string validate(const DriverConfig& config);

enum class FirmwareState {
  Unknown,   ///< not yet reported: the base is held still
  Accepted,  ///< major version 1
  Refused,   ///< another major version: the base is held still and odometry is not trusted
};

enum class CommandSource {
  None,      ///< nothing asked for motion (or the watchdog stopped it)
  Velocity,  ///< cmd_vel
  Motion,    ///< a motion command
  Blocked,   ///< motion was asked for but refused (hazard, firmware)
};

/// How a motion command ended, reported once.
struct MotionOutcome {
  bool succeeded = false;
  std::string message;
  double progress = 0.0;  ///< signed distance [m] or angle [rad] done
};

class KobukiDriver {
 public:
  /// An invalid configuration (see validate()) is kept for the record but the driver then refuses to
  /// drive: every command packet is a stop, cmd_vel and motion goals are refused with configError().
  /// Odometry then uses the Kobuki's geometry if the configured one is invalid (so it is never NaN).
  explicit KobukiDriver(const DriverConfig& config = DriverConfig());

  /// Why the configuration was refused; empty when it is valid.
  const std::string& configError() const { return config_error_; }

  /// A new connection: odometry re-references (pose kept), versions are asked for again.
  void connected(double now);
  /// The link is gone: a running motion command is aborted (its outcome is returned).
  std::optional<MotionOutcome> disconnected(const std::string& reason);

  /// Processes one parsed feedback packet received at host time now [s].
  /// Returns a motion outcome when a motion command ended on this packet.
  std::optional<MotionOutcome> handleFeedback(const protocol::Feedback& feedback, double now);

  /// A velocity request [m/s, rad/s] at host time now [s]. Ignored (returns false, with reason)
  /// while a motion command runs.
  bool setVelocity(const Twist2D& velocity, double now, std::string* reason = nullptr);

  /// Starts a motion command; false with error if refused (hazard, firmware, already running).
  bool startStraight(double distance, std::string& error);
  bool startRotate(double angle, RotationDirection direction, std::string& error);
  /// Aborts a running motion command; returns its outcome, or nullopt if none ran.
  std::optional<MotionOutcome> cancelMotion(const std::string& reason);
  bool motionRunning() const { return controller_.running(); }
  /// The running (or last) motion's kind and signed target [m or rad].
  MotionType motionType() const { return controller_.type(); }
  double motionTarget() const { return controller_.target(); }
  /// Signed distance [m] or angle [rad] still to go of the running motion.
  double motionRemaining() const { return motion_remaining_; }

  /// Time-outs that do not need a packet to happen: a motion command aborts when the sensor data went
  /// stale (its outcome is returned). Call it regularly, also while no feedback arrives.
  std::optional<MotionOutcome> checkTimeouts(double now);
  /// True when no fresh basic-sensors sub-payload came for sensor_timeout (or none yet on this link).
  bool sensorsStale(double now) const;

  /// The packet to send now [s]: base control, plus a version request when one is due.
  std::vector<uint8_t> commandPacket(double now);
  /// A base control packet with speed 0 and radius 0 (what is sent before closing and after opening).
  static std::vector<uint8_t> stopPacket();

  /// Odometry with the configured heading source.
  const DiffDriveOdometry& odometry() const;
  const DiffDriveOdometry& gyroOdometry() const { return gyro_odometry_; }
  const DiffDriveOdometry& encoderOdometry() const { return encoder_odometry_; }
  /// Gyro heading: inertial angle minus its first reading, kept continuous across reconnects
  /// [rad]; nullopt before any inertial data.
  std::optional<double> gyroHeading() const;
  /// Latest yaw rate from the inertial sub-payload [rad/s].
  double gyroRate() const { return gyro_rate_; }

  const std::optional<protocol::BasicSensors>& sensors() const { return sensors_; }
  const Hazards& hazards() const { return hazards_; }
  FirmwareState firmwareState() const { return firmware_state_; }
  const std::optional<protocol::HardwareVersion>& hardwareVersion() const { return hardware_version_; }
  const std::optional<protocol::FirmwareVersion>& firmwareVersion() const { return firmware_version_; }
  const std::optional<protocol::UniqueId>& uniqueId() const { return unique_id_; }

  /// What the last commandPacket() sent [m/s, rad/s] and why.
  const Twist2D& lastCommand() const { return last_command_; }
  CommandSource lastCommandSource() const { return last_source_; }
  /// Why motion is blocked (empty if it is not).
  const std::string& blockReason() const { return block_reason_; }
  /// True while cmd_vel had been used and then stayed silent past the timeout.
  bool watchdogTripped(double now) const;
  uint64_t watchdogTrips() const { return watchdog_trips_; }
  const DriverConfig& config() const { return config_; }

 private:
  std::string motionRefusal(bool backwards_straight) const;
  MotionOutcome outcome(const MotionOutput& out) const;

  DriverConfig config_;
  std::string config_error_;
  DiffDriveOdometry gyro_odometry_;
  DiffDriveOdometry encoder_odometry_;
  MotionController controller_;
  Twist2D motion_command_;
  double motion_remaining_ = 0.0;

  std::optional<protocol::BasicSensors> sensors_;
  Hazards hazards_;
  std::optional<uint16_t> last_sensor_timestamp_;  ///< firmware clock of the last basic sensors [ms]
  std::optional<double> last_fresh_sensors_;       ///< host time of the last one whose timestamp moved [s]
  std::optional<double> last_sensors_;             ///< host time of the last one, moved or not [s]
  bool have_gyro_ = false;
  double gyro_rate_ = 0.0;

  FirmwareState firmware_state_ = FirmwareState::Unknown;
  std::optional<protocol::HardwareVersion> hardware_version_;
  std::optional<protocol::FirmwareVersion> firmware_version_;
  std::optional<protocol::UniqueId> unique_id_;
  std::optional<double> last_version_request_;

  Twist2D requested_velocity_;
  std::optional<double> last_velocity_time_;
  bool was_tripped_ = false;
  uint64_t watchdog_trips_ = 0;
  Twist2D last_command_;
  CommandSource last_source_ = CommandSource::None;
  std::string block_reason_;
};
}  // namespace kobuki_bridge
