// Packet framing (0xAA 0x55, length, payload, XOR checksum) and the dispatch of a payload's
// sub-payloads into typed structs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "kobuki_bridge/payloads.h"

namespace kobuki_bridge {
namespace protocol {
/// XOR of the length byte and every payload byte.
uint8_t checksum(const uint8_t* payload, std::size_t size);

/// Frames a payload [<= 255 bytes] into a full packet; throws std::length_error if it is longer.
std::vector<uint8_t> buildPacket(const std::vector<uint8_t>& payload);

/// True if the payload is a chain of [id][len][data] whose lengths exactly cover size [bytes].
bool isWellFormed(const uint8_t* payload, std::size_t size);

/// Calls visit(id, data, length) for every sub-payload, after checking the whole chain first:
/// a payload that is not well formed visits nothing and returns false. data points into payload.
bool forEachSubPayload(const uint8_t* payload, std::size_t size,
                       const std::function<void(uint8_t id, const uint8_t* data, std::size_t length)>& visit);

/// Everything one feedback packet carried. A sub-payload that is absent stays empty.
struct Feedback {
  std::optional<BasicSensors> basic_sensors;
  std::optional<DockingIr> docking_ir;
  std::optional<Inertial> inertial;
  std::optional<CliffAdc> cliff_adc;
  std::optional<MotorCurrent> motor_current;
  std::optional<HardwareVersion> hardware_version;
  std::optional<FirmwareVersion> firmware_version;
  std::optional<RawGyro> raw_gyro;
  std::optional<GeneralPurposeInput> general_purpose_input;
  std::optional<UniqueId> unique_id;
  std::optional<ControllerInfo> controller_info;
  std::vector<uint8_t> unknown_ids;    ///< ids skipped by their length
  std::vector<uint8_t> malformed_ids;  ///< known ids whose length did not fit; skipped

  /// Appends every present sub-payload in id order (the simulator's packet body).
  void serialise(std::vector<uint8_t>& payload) const;
};

/// Parses a feedback payload (the finder already checked framing). Returns false, leaving
/// out cleared, only if the sub-payload chain is broken.
bool parseFeedback(const uint8_t* payload, std::size_t size, Feedback& out);

/// Everything one command packet carried.
struct Commands {
  std::optional<BaseControl> base_control;
  std::optional<Sound> sound;
  std::optional<SoundSequence> sound_sequence;
  std::optional<RequestExtra> request_extra;
  std::optional<GeneralPurposeOutput> general_purpose_output;
  std::optional<SetControllerGains> set_controller_gains;
  std::optional<GetControllerGains> get_controller_gains;
  std::vector<uint8_t> unknown_ids;
  std::vector<uint8_t> malformed_ids;

  void serialise(std::vector<uint8_t>& payload) const;
};

/// Parses a command payload; same contract as parseFeedback.
bool parseCommands(const uint8_t* payload, std::size_t size, Commands& out);
}  // namespace protocol
}  // namespace kobuki_bridge
