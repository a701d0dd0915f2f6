// Physical and protocol constants of the Kobuki base.
#pragma once

#include <cstddef>
#include <cstdint>

namespace kobuki_bridge {
/// Distance between the wheel contact points [m].
constexpr double kWheelBase = 0.230;
/// Wheel radius [m].
constexpr double kWheelRadius = 0.035;
/// Encoder ticks per motor revolution [ticks].
constexpr double kTicksPerMotorRevolution = 52.0;
/// Gear ratio motor : wheel [-].
constexpr double kGearRatio = 49.583;
/// Encoder ticks per wheel revolution [ticks] (52 * 49.583 = 2578.33).
constexpr double kTicksPerWheelRevolution = kTicksPerMotorRevolution * kGearRatio;
/// Hardware speed limit [m/s].
constexpr double kMaxLinearSpeed = 0.7;
/// The gyro is reliable below 110 deg/s [rad/s].
constexpr double kMaxReliableAngularSpeed = 110.0 * 3.14159265358979323846 / 180.0;
/// Period of the feedback stream [s].
constexpr double kFeedbackPeriod = 0.020;
/// Serial line speed [baud].
constexpr int kBaudRate = 115200;
/// The only firmware major version this bridge speaks [-].
constexpr uint8_t kSupportedFirmwareMajor = 1;

namespace protocol {
constexpr uint8_t kHeader0 = 0xAA;
constexpr uint8_t kHeader1 = 0x55;
/// Header (2) + length (1) bytes in front of the payload [bytes].
constexpr std::size_t kPreambleSize = 3;
/// Checksum byte after the payload [bytes].
constexpr std::size_t kChecksumSize = 1;
/// The length byte is a u8, so a payload holds at most 255 bytes [bytes].
constexpr std::size_t kMaxPayloadSize = 255;
/// Inertial angle unit [rad per digit] (0.01 deg).
constexpr double kInertialAngleUnit = 0.01 * 3.14159265358979323846 / 180.0;
/// Raw gyro unit [rad/s per digit] (0.00875 deg/s).
constexpr double kRawGyroUnit = 0.00875 * 3.14159265358979323846 / 180.0;
/// Battery voltage unit [V per digit].
constexpr double kBatteryVoltageUnit = 0.1;
}  // namespace protocol
}  // namespace kobuki_bridge
