// A simulated Kobuki: parses command bytes, integrates commanded wheel speeds into true motion,
// encoder ticks and a biased, noisy gyro, and produces feedback packets with optional faults
// (corrupt bytes, truncated packets, garbage). ROS-free; the node wraps it in a pseudo-terminal.
//
// When commands stop: the simulated base keeps driving at the last base control command it received,
// forever (also while "unplugged"), until another command arrives. The Kobuki's published protocol
// description documents no firmware-side command timeout, and the reference driver implements the
// command timeout on the host (its cmd_vel timeout); so nothing known guarantees that the real base
// stops by itself. The simulator takes that worst case on purpose: any stop a test observes comes from
// the host side (the bridge's watchdog, its stale-data stop, the stop it sends on open and close).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "kobuki_bridge/constants.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/packet.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/velocity_command.h"

namespace kobuki_bridge {
namespace sim {
struct SimConfig {
  double wheel_base = kWheelBase;                                ///< true wheel base [m]
  double wheel_radius = kWheelRadius;                            ///< [m]
  double ticks_per_wheel_revolution = kTicksPerWheelRevolution;  ///< [ticks]
  double motor_time_constant = 0.05;                             ///< wheel speed follows the command with this lag [s]
  double max_wheel_speed = kMaxLinearSpeed;                      ///< [m/s]

  // Error model. Defaults calibrated so that a 3 m square driven with the motion commands ends about
  // 150 mm off with encoder heading and about 37 mm off with gyro heading (the thesis's numbers).
  double wheel_slip = 0.003;      ///< mean longitudinal slip: the ground moves this much less than the wheels [-]
  double rotation_slip = 0.0083;  ///< scrub when turning: true yaw = wheel yaw * (1 - rotation_slip) [-]
  double slip_noise = 0.002;      ///< standard deviation of per-step, per-wheel slip [-]
  double gyro_bias = 4.0e-4;      ///< residual gyro drift [rad/s]
  double gyro_scale_error = 0.0;  ///< gyro reads (1 + this) * true rate [-]
  double gyro_noise = 0.002;      ///< standard deviation of each gyro rate sample [rad/s]
  uint32_t seed = 1;

  // What the base reports about itself.
  protocol::Version hardware_version{4, 0, 1};  ///< 1.0.4 (patch, minor, major)
  protocol::Version firmware_version{0, 2, 1};  ///< 1.2.0
  uint32_t unique_id[3] = {0x4B4F4255, 0x4B492D53, 0x494D0001};
  double battery_voltage = 16.2;  ///< [V]

  // Counters start near their wrap so every run crosses it.
  uint16_t initial_timestamp = 65000;  ///< [ms]
  uint16_t initial_left_encoder = 65000;
  uint16_t initial_right_encoder = 100;
  double initial_gyro_angle = 3.0;  ///< firmware heading at power-on [rad]

  // Stream content.
  int raw_gyro_samples = 2;          ///< raw gyro samples per packet (0 = no raw gyro sub-payload)
  bool shuffle_subpayloads = false;  ///< send sub-payloads in random order
  bool unknown_subpayload = false;   ///< add a sub-payload with an id the bridge does not know

  // Faults, each a probability per packet [0..1].
  double corrupt_probability = 0.0;   ///< flip 1-3 random bytes
  double truncate_probability = 0.0;  ///< send only a random prefix
  double garbage_probability = 0.0;   ///< prepend 1-16 random bytes
};

struct SimStatistics {
  uint64_t packets_sent = 0;
  uint64_t packets_corrupted = 0;
  uint64_t packets_truncated = 0;
  uint64_t garbage_bursts = 0;
  uint64_t commands_received = 0;
  uint64_t bad_command_packets = 0;  ///< command bytes that did not frame
};

class SimulatedBase {
 public:
  explicit SimulatedBase(const SimConfig& config = SimConfig());

  /// Consumes bytes the host wrote (any chunking) and applies the commands they frame.
  void receive(const uint8_t* data, std::size_t size);

  /// Advances time by dt [s] and returns the next feedback packet's bytes, faults applied.
  std::vector<uint8_t> step(double dt);

  /// Scripted motion instead of the commands: over dt [s] the true pose moves to target exactly (its component
  /// along the heading; a differential drive cannot move sideways), and the wheel encoders and the gyro measure
  /// that motion through the same error model (the wheels turn more than the ground moves by the slip, the
  /// gyro adds bias and noise). Returns the feedback packet like step().
  std::vector<uint8_t> stepTo(const Pose2D& target, double dt);

  /// Sets what the bumper, cliff and wheel-drop sensors report (kBumper* etc. bits).
  void setHazards(uint8_t bumper, uint8_t cliff, uint8_t wheel_drop);

  const Pose2D& truePose() const { return pose_; }
  const Twist2D& trueTwist() const { return twist_; }
  /// Time since start [s].
  double time() const { return time_; }
  const protocol::BaseControl& lastCommand() const { return command_; }
  const SimStatistics& statistics() const { return stats_; }
  const SimConfig& config() const { return config_; }

 private:
  void applyCommands(const protocol::Commands& commands);
  protocol::Feedback buildFeedback(double measured_rate);
  /// The part of a step after the motion: gyro, clocks, feedback packet, faults. Takes the step's normal
  /// distribution so the random sequence of a seed stays what it was before scripted motion existed.
  std::vector<uint8_t> finishStep(double dt, std::normal_distribution<double>& unit);
  /// Wheel travel [m] into the encoder counts.
  void countTicks(double d_left_wheel, double d_right_wheel);
  /// The true pose moves by ds [m] along the mean heading of a turn by d_theta [rad]; the twist follows, over dt [s].
  void moveOnGround(double ds, double d_theta, double dt);
  std::vector<uint8_t> injectFaults(std::vector<uint8_t> packet);

  SimConfig config_;
  std::mt19937 rng_;
  protocol::PacketFinder command_finder_;
  protocol::BaseControl command_;
  uint16_t pending_extra_ = 0;
  bool pending_gains_ = false;
  protocol::Gains gains_;

  double time_ = 0.0;
  double timestamp_ms_ = 0.0;                    ///< unwrapped firmware clock [ms]
  WheelSpeeds wheel_speed_;                      ///< actual wheel surface speed [m/s]
  double left_ticks_ = 0.0, right_ticks_ = 0.0;  ///< unwrapped encoder counts [ticks]
  double gyro_angle_ = 0.0;                      ///< firmware-integrated heading [rad]
  Pose2D pose_;
  Twist2D twist_;
  uint8_t raw_frame_id_ = 0;
  uint8_t bumper_ = 0, cliff_ = 0, wheel_drop_ = 0;
  SimStatistics stats_;
};
}  // namespace sim
}  // namespace kobuki_bridge
