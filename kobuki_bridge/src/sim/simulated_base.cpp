#include "kobuki_bridge/sim/simulated_base.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kobuki_bridge {
namespace sim {
namespace {
int16_t saturate16(double value) {
  const double r = std::round(value);
  if (r > std::numeric_limits<int16_t>::max()) return std::numeric_limits<int16_t>::max();
  if (r < std::numeric_limits<int16_t>::min()) return std::numeric_limits<int16_t>::min();
  return static_cast<int16_t>(r);
}

uint16_t wrap16(double value) {
  const double m = std::fmod(std::floor(value), 65536.0);
  return static_cast<uint16_t>(m < 0.0 ? m + 65536.0 : m);
}

double clampAbs(double value, double limit) { return std::max(-limit, std::min(limit, value)); }
}  // namespace

SimulatedBase::SimulatedBase(const SimConfig& config) : config_(config), rng_(config.seed), command_finder_(true) {
  timestamp_ms_ = config_.initial_timestamp;
  left_ticks_ = config_.initial_left_encoder;
  right_ticks_ = config_.initial_right_encoder;
  gyro_angle_ = config_.initial_gyro_angle;
}

void SimulatedBase::receive(const uint8_t* data, std::size_t size) {
  command_finder_.push(data, size);
  std::vector<uint8_t> payload;
  while (command_finder_.next(payload)) {
    protocol::Commands commands;
    if (protocol::parseCommands(payload.data(), payload.size(), commands)) applyCommands(commands);
  }
  const auto& finder_stats = command_finder_.statistics();
  stats_.bad_command_packets = finder_stats.checksum_errors + finder_stats.malformed_packets;
}

void SimulatedBase::applyCommands(const protocol::Commands& commands) {
  ++stats_.commands_received;
  if (commands.base_control) command_ = *commands.base_control;
  if (commands.request_extra) pending_extra_ |= commands.request_extra->flags;
  if (commands.set_controller_gains) gains_ = *commands.set_controller_gains;
  if (commands.get_controller_gains) pending_gains_ = true;
}

void SimulatedBase::setHazards(uint8_t bumper, uint8_t cliff, uint8_t wheel_drop) {
  bumper_ = bumper;
  cliff_ = cliff;
  wheel_drop_ = wheel_drop;
}

std::vector<uint8_t> SimulatedBase::step(double dt) {
  std::normal_distribution<double> unit(0.0, 1.0);

  // Motors track the commanded wheel speeds with a first-order lag.
  WheelSpeeds target = baseControlToWheelSpeeds(command_, config_.wheel_base);
  target.left = clampAbs(target.left, config_.max_wheel_speed);
  target.right = clampAbs(target.right, config_.max_wheel_speed);
  const double alpha = dt / (config_.motor_time_constant + dt);
  wheel_speed_.left += alpha * (target.left - wheel_speed_.left);
  wheel_speed_.right += alpha * (target.right - wheel_speed_.right);

  // Encoders count wheel rotation; the ground moves less (slip) and turns less (scrub).
  const double d_left_wheel = wheel_speed_.left * dt;
  const double d_right_wheel = wheel_speed_.right * dt;
  countTicks(d_left_wheel, d_right_wheel);
  const double d_left = d_left_wheel * (1.0 - config_.wheel_slip - config_.slip_noise * unit(rng_));
  const double d_right = d_right_wheel * (1.0 - config_.wheel_slip - config_.slip_noise * unit(rng_));
  const double ds = (d_left + d_right) / 2.0;
  const double d_theta = (d_right - d_left) / config_.wheel_base * (1.0 - config_.rotation_slip);
  moveOnGround(ds, d_theta, dt);
  return finishStep(dt, unit);
}

std::vector<uint8_t> SimulatedBase::stepTo(const Pose2D& target, double dt) {
  std::normal_distribution<double> unit(0.0, 1.0);
  const double d_theta = normalizeAngle(target.theta - pose_.theta);
  const double mid = pose_.theta + d_theta / 2.0;
  const double ds = (target.x - pose_.x) * std::cos(mid) + (target.y - pose_.y) * std::sin(mid);
  // Ground displacement of each wheel for that motion (the inverse of step()'s scrub), then the wheels' own
  // rotation, which exceeds it by the slip: that is what the encoders count.
  const double wheel_turn = d_theta / (1.0 - config_.rotation_slip) * config_.wheel_base / 2.0;
  const double d_left = (ds - wheel_turn) / (1.0 - config_.wheel_slip - config_.slip_noise * unit(rng_));
  const double d_right = (ds + wheel_turn) / (1.0 - config_.wheel_slip - config_.slip_noise * unit(rng_));
  countTicks(d_left, d_right);
  wheel_speed_.left = dt > 0.0 ? d_left / dt : 0.0;
  wheel_speed_.right = dt > 0.0 ? d_right / dt : 0.0;
  moveOnGround(ds, d_theta, dt);
  return finishStep(dt, unit);
}

void SimulatedBase::countTicks(double d_left_wheel, double d_right_wheel) {
  const double ticks_per_metre = config_.ticks_per_wheel_revolution / (2.0 * M_PI * config_.wheel_radius);
  left_ticks_ += d_left_wheel * ticks_per_metre;
  right_ticks_ += d_right_wheel * ticks_per_metre;
}

void SimulatedBase::moveOnGround(double ds, double d_theta, double dt) {
  const double mid = pose_.theta + d_theta / 2.0;
  pose_.x += ds * std::cos(mid);
  pose_.y += ds * std::sin(mid);
  pose_.theta = normalizeAngle(pose_.theta + d_theta);
  twist_.linear = dt > 0.0 ? ds / dt : 0.0;
  twist_.angular = dt > 0.0 ? d_theta / dt : 0.0;
}

std::vector<uint8_t> SimulatedBase::finishStep(double dt, std::normal_distribution<double>& unit) {
  // The firmware integrates a biased, noisy gyro rate into its heading.
  const double measured_rate =
      twist_.angular * (1.0 + config_.gyro_scale_error) + config_.gyro_bias + config_.gyro_noise * unit(rng_);
  gyro_angle_ = normalizeAngle(gyro_angle_ + measured_rate * dt);
  time_ += dt;
  timestamp_ms_ += dt * 1000.0;

  std::vector<uint8_t> payload;
  buildFeedback(measured_rate).serialise(payload);
  if (config_.shuffle_subpayloads || config_.unknown_subpayload) {
    // Split into sub-payloads, optionally add an unknown one, optionally shuffle.
    std::vector<std::vector<uint8_t>> parts;
    protocol::forEachSubPayload(payload.data(), payload.size(),
                                [&parts](uint8_t id, const uint8_t* data, std::size_t n) {
                                  std::vector<uint8_t> part{id, static_cast<uint8_t>(n)};
                                  part.insert(part.end(), data, data + n);
                                  parts.push_back(std::move(part));
                                });
    if (config_.unknown_subpayload)
      parts.push_back({0x63, 4, 0xAA, 0x55, 0x01, 0x0F});  // id 99 holding header-like bytes
    if (config_.shuffle_subpayloads) std::shuffle(parts.begin(), parts.end(), rng_);
    payload.clear();
    for (const auto& part : parts)
      if (payload.size() + part.size() <= protocol::kMaxPayloadSize)
        payload.insert(payload.end(), part.begin(), part.end());
  }
  ++stats_.packets_sent;
  return injectFaults(protocol::buildPacket(payload));
}

protocol::Feedback SimulatedBase::buildFeedback(double measured_rate) {
  std::normal_distribution<double> unit(0.0, 1.0);
  protocol::Feedback f;
  protocol::BasicSensors basic;
  basic.timestamp = wrap16(timestamp_ms_);
  basic.bumper = bumper_;
  basic.cliff = cliff_;
  basic.wheel_drop = wheel_drop_;
  basic.left_encoder = wrap16(left_ticks_);
  basic.right_encoder = wrap16(right_ticks_);
  basic.left_pwm = static_cast<int8_t>(clampAbs(wheel_speed_.left / config_.max_wheel_speed * 100.0, 100.0));
  basic.right_pwm = static_cast<int8_t>(clampAbs(wheel_speed_.right / config_.max_wheel_speed * 100.0, 100.0));
  basic.battery = static_cast<uint8_t>(std::lround(config_.battery_voltage / protocol::kBatteryVoltageUnit));
  f.basic_sensors = basic;

  protocol::Inertial inertial;
  inertial.angle = saturate16(gyro_angle_ / protocol::kInertialAngleUnit);
  inertial.angle_rate = saturate16(measured_rate / protocol::kInertialAngleUnit);
  f.inertial = inertial;

  f.docking_ir = protocol::DockingIr{};
  f.cliff_adc = protocol::CliffAdc{static_cast<uint16_t>(cliff_ & 0x01 ? 200 : 2500),
                                   static_cast<uint16_t>(cliff_ & 0x02 ? 200 : 2500),
                                   static_cast<uint16_t>(cliff_ & 0x04 ? 200 : 2500)};
  f.motor_current = protocol::MotorCurrent{static_cast<uint8_t>(std::fabs(wheel_speed_.left) * 20.0),
                                           static_cast<uint8_t>(std::fabs(wheel_speed_.right) * 20.0)};
  f.general_purpose_input = protocol::GeneralPurposeInput{};

  if (config_.raw_gyro_samples > 0) {
    protocol::RawGyro raw;
    raw.frame_id = raw_frame_id_++;
    for (int i = 0; i < config_.raw_gyro_samples; ++i) {
      // Robot axes to chip axes: robot x = -raw y, robot y = raw x.
      const double robot_x = config_.gyro_noise * unit(rng_);
      const double robot_y = config_.gyro_noise * unit(rng_);
      const double robot_z = measured_rate + (i > 0 ? config_.gyro_noise * unit(rng_) : 0.0);
      protocol::RawGyro::Sample s;
      s.x = saturate16(robot_y / protocol::kRawGyroUnit);
      s.y = saturate16(-robot_x / protocol::kRawGyroUnit);
      s.z = saturate16(robot_z / protocol::kRawGyroUnit);
      raw.samples.push_back(s);
    }
    f.raw_gyro = raw;
  }

  if (pending_extra_ & protocol::RequestExtra::kHardwareVersion) {
    protocol::HardwareVersion hw;
    static_cast<protocol::Version&>(hw) = config_.hardware_version;
    f.hardware_version = hw;
  }
  if (pending_extra_ & protocol::RequestExtra::kFirmwareVersion) {
    protocol::FirmwareVersion fw;
    static_cast<protocol::Version&>(fw) = config_.firmware_version;
    f.firmware_version = fw;
  }
  if (pending_extra_ & protocol::RequestExtra::kUniqueId) {
    protocol::UniqueId uid;
    uid.words = {config_.unique_id[0], config_.unique_id[1], config_.unique_id[2]};
    f.unique_id = uid;
  }
  pending_extra_ = 0;
  if (pending_gains_) {
    protocol::ControllerInfo info;
    static_cast<protocol::Gains&>(info) = gains_;
    f.controller_info = info;
    pending_gains_ = false;
  }
  return f;
}

std::vector<uint8_t> SimulatedBase::injectFaults(std::vector<uint8_t> packet) {
  std::uniform_real_distribution<double> chance(0.0, 1.0);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<uint8_t> out;
  if (config_.garbage_probability > 0.0 && chance(rng_) < config_.garbage_probability) {
    ++stats_.garbage_bursts;
    const int n = 1 + byte(rng_) % 16;
    for (int i = 0; i < n; ++i)
      out.push_back(static_cast<uint8_t>(chance(rng_) < 0.25 ? protocol::kHeader0 : byte(rng_)));
  }
  if (config_.corrupt_probability > 0.0 && chance(rng_) < config_.corrupt_probability) {
    ++stats_.packets_corrupted;
    const int flips = 1 + byte(rng_) % 3;
    for (int i = 0; i < flips; ++i)
      packet[static_cast<std::size_t>(byte(rng_)) % packet.size()] ^= static_cast<uint8_t>(1 + byte(rng_) % 255);
  }
  if (config_.truncate_probability > 0.0 && chance(rng_) < config_.truncate_probability) {
    ++stats_.packets_truncated;
    packet.resize(1 + static_cast<std::size_t>(byte(rng_)) % (packet.size() - 1));
  }
  out.insert(out.end(), packet.begin(), packet.end());
  return out;
}
}  // namespace sim
}  // namespace kobuki_bridge
