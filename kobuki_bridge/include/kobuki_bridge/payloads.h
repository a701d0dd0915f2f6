// One struct per Kobuki sub-payload, each with serialise (appends [id][len][data]) and
// deserialise (reads the data part of one sub-payload). Layouts follow the Kobuki serial protocol;
// all multi-byte fields are little-endian.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace kobuki_bridge {
namespace protocol {
/// Sub-payload ids the base sends.
enum FeedbackId : uint8_t {
  kBasicSensorsId = 1,
  kDockingIrId = 3,
  kInertialId = 4,
  kCliffAdcId = 5,
  kMotorCurrentId = 6,
  kHardwareVersionId = 10,
  kFirmwareVersionId = 11,
  kRawGyroId = 13,
  kGeneralPurposeInputId = 16,
  kUniqueIdId = 19,
  kControllerInfoId = 21,
};

/// Sub-payload ids the host sends.
enum CommandId : uint8_t {
  kBaseControlId = 1,
  kSoundId = 3,
  kSoundSequenceId = 4,
  kRequestExtraId = 9,
  kGeneralPurposeOutputId = 12,
  kSetControllerGainsId = 13,
  kGetControllerGainsId = 14,
};

// ---------------------------------------------------------------- feedback

/// Id 1, 15 bytes: the core sensors, sent in every feedback packet.
struct BasicSensors {
  static constexpr uint8_t kId = kBasicSensorsId;
  static constexpr uint8_t kLength = 15;
  // Bit masks of bumper, wheel_drop, cliff, buttons and overcurrent.
  static constexpr uint8_t kBumperRight = 0x01, kBumperCentre = 0x02, kBumperLeft = 0x04;
  static constexpr uint8_t kWheelDropRight = 0x01, kWheelDropLeft = 0x02;
  static constexpr uint8_t kCliffRight = 0x01, kCliffCentre = 0x02, kCliffLeft = 0x04;
  static constexpr uint8_t kButton0 = 0x01, kButton1 = 0x02, kButton2 = 0x04;
  static constexpr uint8_t kOvercurrentLeft = 0x01, kOvercurrentRight = 0x02;

  uint16_t timestamp = 0;      ///< firmware clock, wraps every 65.536 s [ms]
  uint8_t bumper = 0;          ///< kBumper* bits
  uint8_t wheel_drop = 0;      ///< kWheelDrop* bits
  uint8_t cliff = 0;           ///< kCliff* bits
  uint16_t left_encoder = 0;   ///< wrapping tick counter [ticks]
  uint16_t right_encoder = 0;  ///< wrapping tick counter [ticks]
  int8_t left_pwm = 0;         ///< motor PWM [%]
  int8_t right_pwm = 0;        ///< motor PWM [%]
  uint8_t buttons = 0;         ///< kButton* bits
  uint8_t charger = 0;         ///< charger state code (0 discharging, 2/6 dock, 18/22 adapter)
  uint8_t battery = 0;         ///< battery voltage [0.1 V]
  uint8_t overcurrent = 0;     ///< kOvercurrent* bits

  void serialise(std::vector<uint8_t>& out) const;
  /// Reads the data of one sub-payload [length bytes]; false if length is not kLength.
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 3, 3 bytes: docking IR receivers, one code byte each.
struct DockingIr {
  static constexpr uint8_t kId = kDockingIrId;
  static constexpr uint8_t kLength = 3;
  uint8_t right = 0, central = 0, left = 0;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 4, 7 bytes: heading integrated by the firmware from the gyro.
struct Inertial {
  static constexpr uint8_t kId = kInertialId;
  static constexpr uint8_t kLength = 7;
  int16_t angle = 0;       ///< heading [0.01 deg]
  int16_t angle_rate = 0;  ///< yaw rate [0.01 deg/s]
  std::array<uint8_t, 3> unused{};
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 5, 6 bytes: cliff sensor ADC readings.
struct CliffAdc {
  static constexpr uint8_t kId = kCliffAdcId;
  static constexpr uint8_t kLength = 6;
  uint16_t right = 0, central = 0, left = 0;  ///< 12-bit ADC values [digits]
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 6, 2 bytes: wheel motor currents.
struct MotorCurrent {
  static constexpr uint8_t kId = kMotorCurrentId;
  static constexpr uint8_t kLength = 2;
  uint8_t left = 0, right = 0;  ///< motor current [10 mA]
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Version triple as sent in ids 10 and 11: patch, minor, major, one zero byte.
struct Version {
  static constexpr uint8_t kLength = 4;
  uint8_t patch = 0, minor = 0, major = 0;
  std::string toString() const;  ///< "major.minor.patch"
  bool operator==(const Version& other) const {
    return patch == other.patch && minor == other.minor && major == other.major;
  }
};

/// Id 10, 4 bytes: hardware version (sent on request).
struct HardwareVersion : Version {
  static constexpr uint8_t kId = kHardwareVersionId;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 11, 4 bytes: firmware version (sent on request).
struct FirmwareVersion : Version {
  static constexpr uint8_t kId = kFirmwareVersionId;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 13, 2 + 6N bytes: raw 3-axis gyro samples in chip axes (robot x = -raw y, robot y = raw x).
struct RawGyro {
  static constexpr uint8_t kId = kRawGyroId;
  struct Sample {
    int16_t x = 0, y = 0, z = 0;  ///< angular rate in chip axes [0.00875 deg/s]
  };
  /// Angular rate in robot axes [rad/s].
  struct RobotRate {
    double x = 0.0, y = 0.0, z = 0.0;
  };
  /// Converts one chip-axes sample to robot axes (x = -raw y, y = raw x, z = raw z).
  static RobotRate toRobotAxes(const Sample& sample);

  uint8_t frame_id = 0;  ///< rolling sample counter
  std::vector<Sample> samples;
  void serialise(std::vector<uint8_t>& out) const;
  /// False if the count byte is not a multiple of 3 or disagrees with length [bytes].
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 16, 16 bytes: general-purpose inputs.
struct GeneralPurposeInput {
  static constexpr uint8_t kId = kGeneralPurposeInputId;
  static constexpr uint8_t kLength = 16;
  uint16_t digital_input = 0;        ///< bits 0..3
  std::array<uint16_t, 4> analog{};  ///< 12-bit ADC, 3.3 V full scale [digits]
  std::array<uint8_t, 6> unused{};
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Id 19, 12 bytes: the base's unique id (sent on request).
struct UniqueId {
  static constexpr uint8_t kId = kUniqueIdId;
  static constexpr uint8_t kLength = 12;
  std::array<uint32_t, 3> words{};
  std::string toString() const;  ///< "xxxxxxxx-xxxxxxxx-xxxxxxxx"
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Wheel PID gains as ids 13 and 21 carry them (each gain scaled by 1000).
struct Gains {
  static constexpr uint8_t kLength = 13;
  uint8_t type = 0;              ///< 0 factory default, 1 user configured
  uint32_t p = 0, i = 0, d = 0;  ///< gain * 1000 [-]
};

/// Id 21, 13 bytes: current controller gains (answer to GetControllerGains).
struct ControllerInfo : Gains {
  static constexpr uint8_t kId = kControllerInfoId;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

// ---------------------------------------------------------------- commands

/// Command id 1, 4 bytes: drive. radius 0 = straight, radius 1 = rotate in place (speed =
/// wheel_base * omega / 2, positive counter-clockwise), otherwise speed of the outer wheel.
struct BaseControl {
  static constexpr uint8_t kId = kBaseControlId;
  static constexpr uint8_t kLength = 4;
  int16_t speed = 0;   ///< [mm/s]
  int16_t radius = 0;  ///< [mm]
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 3, 3 bytes: a tone.
struct Sound {
  static constexpr uint8_t kId = kSoundId;
  static constexpr uint8_t kLength = 3;
  uint16_t note = 0;     ///< 1 / (frequency * 0.00000275) [-]
  uint8_t duration = 0;  ///< [ms]
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 4, 1 byte: one of the built-in sound sequences (0 on .. 6 cleaning end).
struct SoundSequence {
  static constexpr uint8_t kId = kSoundSequenceId;
  static constexpr uint8_t kLength = 1;
  uint8_t sequence = 0;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 9, 2 bytes: ask for the on-request feedback sub-payloads.
struct RequestExtra {
  static constexpr uint8_t kId = kRequestExtraId;
  static constexpr uint8_t kLength = 2;
  static constexpr uint16_t kHardwareVersion = 0x01, kFirmwareVersion = 0x02, kUniqueId = 0x08;
  uint16_t flags = 0;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 12, 2 bytes: digital outputs, external power rails and LEDs.
struct GeneralPurposeOutput {
  static constexpr uint8_t kId = kGeneralPurposeOutputId;
  static constexpr uint8_t kLength = 2;
  static constexpr uint16_t kPower3v3 = 0x0010, kPower5v = 0x0020, kPower12v5a = 0x0040, kPower12v1a5 = 0x0080,
                            kLed1Red = 0x0100, kLed1Green = 0x0200, kLed2Red = 0x0400, kLed2Green = 0x0800;
  uint16_t flags = 0;  ///< bits 0..3 digital outputs, then the masks above
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 13, 13 bytes: set the wheel controller gains.
struct SetControllerGains : Gains {
  static constexpr uint8_t kId = kSetControllerGainsId;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};

/// Command id 14, 1 byte: ask for ControllerInfo (id 21).
struct GetControllerGains {
  static constexpr uint8_t kId = kGetControllerGainsId;
  static constexpr uint8_t kLength = 1;
  uint8_t unused = 0;
  void serialise(std::vector<uint8_t>& out) const;
  bool deserialise(const uint8_t* data, std::size_t length);
};
}  // namespace protocol
}  // namespace kobuki_bridge
