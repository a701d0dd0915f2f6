#include "kobuki_bridge/packet.h"

#include <stdexcept>

#include "kobuki_bridge/constants.h"

namespace kobuki_bridge {
namespace protocol {
uint8_t checksum(const uint8_t* payload, std::size_t size) {
  uint8_t sum = static_cast<uint8_t>(size);
  for (std::size_t i = 0; i < size; ++i) sum ^= payload[i];
  return sum;
}

std::vector<uint8_t> buildPacket(const std::vector<uint8_t>& payload) {
  if (payload.size() > kMaxPayloadSize) throw std::length_error("Kobuki payload longer than 255 bytes");
  std::vector<uint8_t> packet;
  packet.reserve(payload.size() + kPreambleSize + kChecksumSize);
  packet.push_back(kHeader0);
  packet.push_back(kHeader1);
  packet.push_back(static_cast<uint8_t>(payload.size()));
  packet.insert(packet.end(), payload.begin(), payload.end());
  packet.push_back(checksum(payload.data(), payload.size()));
  return packet;
}

bool isWellFormed(const uint8_t* payload, std::size_t size) {
  std::size_t pos = 0;
  while (pos < size) {
    if (size - pos < 2) return false;
    const std::size_t length = payload[pos + 1];
    pos += 2;
    if (size - pos < length) return false;
    pos += length;
  }
  return true;
}

bool forEachSubPayload(const uint8_t* payload, std::size_t size,
                       const std::function<void(uint8_t, const uint8_t*, std::size_t)>& visit) {
  if (!isWellFormed(payload, size)) return false;
  std::size_t pos = 0;
  while (pos < size) {
    const uint8_t id = payload[pos];
    const std::size_t length = payload[pos + 1];
    visit(id, payload + pos + 2, length);
    pos += 2 + length;
  }
  return true;
}

namespace {
// Deserialises into a fresh optional; a known id with a bad length is recorded as malformed.
template <typename T>
void take(std::optional<T>& slot, const uint8_t* data, std::size_t length, uint8_t id,
          std::vector<uint8_t>& malformed) {
  T value;
  if (value.deserialise(data, length))
    slot = value;
  else
    malformed.push_back(id);
}
}  // namespace

void Feedback::serialise(std::vector<uint8_t>& payload) const {
  if (basic_sensors) basic_sensors->serialise(payload);
  if (docking_ir) docking_ir->serialise(payload);
  if (inertial) inertial->serialise(payload);
  if (cliff_adc) cliff_adc->serialise(payload);
  if (motor_current) motor_current->serialise(payload);
  if (hardware_version) hardware_version->serialise(payload);
  if (firmware_version) firmware_version->serialise(payload);
  if (raw_gyro) raw_gyro->serialise(payload);
  if (general_purpose_input) general_purpose_input->serialise(payload);
  if (unique_id) unique_id->serialise(payload);
  if (controller_info) controller_info->serialise(payload);
}

bool parseFeedback(const uint8_t* payload, std::size_t size, Feedback& out) {
  out = Feedback();
  Feedback parsed;
  const bool ok = forEachSubPayload(payload, size, [&parsed](uint8_t id, const uint8_t* data, std::size_t length) {
    auto& bad = parsed.malformed_ids;
    switch (id) {
      case kBasicSensorsId:
        take(parsed.basic_sensors, data, length, id, bad);
        break;
      case kDockingIrId:
        take(parsed.docking_ir, data, length, id, bad);
        break;
      case kInertialId:
        take(parsed.inertial, data, length, id, bad);
        break;
      case kCliffAdcId:
        take(parsed.cliff_adc, data, length, id, bad);
        break;
      case kMotorCurrentId:
        take(parsed.motor_current, data, length, id, bad);
        break;
      case kHardwareVersionId:
        take(parsed.hardware_version, data, length, id, bad);
        break;
      case kFirmwareVersionId:
        take(parsed.firmware_version, data, length, id, bad);
        break;
      case kRawGyroId:
        take(parsed.raw_gyro, data, length, id, bad);
        break;
      case kGeneralPurposeInputId:
        take(parsed.general_purpose_input, data, length, id, bad);
        break;
      case kUniqueIdId:
        take(parsed.unique_id, data, length, id, bad);
        break;
      case kControllerInfoId:
        take(parsed.controller_info, data, length, id, bad);
        break;
      default:
        parsed.unknown_ids.push_back(id);
        break;
    }
  });
  if (ok) out = std::move(parsed);
  return ok;
}

void Commands::serialise(std::vector<uint8_t>& payload) const {
  if (base_control) base_control->serialise(payload);
  if (sound) sound->serialise(payload);
  if (sound_sequence) sound_sequence->serialise(payload);
  if (request_extra) request_extra->serialise(payload);
  if (general_purpose_output) general_purpose_output->serialise(payload);
  if (set_controller_gains) set_controller_gains->serialise(payload);
  if (get_controller_gains) get_controller_gains->serialise(payload);
}

bool parseCommands(const uint8_t* payload, std::size_t size, Commands& out) {
  out = Commands();
  Commands parsed;
  const bool ok = forEachSubPayload(payload, size, [&parsed](uint8_t id, const uint8_t* data, std::size_t length) {
    auto& bad = parsed.malformed_ids;
    switch (id) {
      case kBaseControlId:
        take(parsed.base_control, data, length, id, bad);
        break;
      case kSoundId:
        take(parsed.sound, data, length, id, bad);
        break;
      case kSoundSequenceId:
        take(parsed.sound_sequence, data, length, id, bad);
        break;
      case kRequestExtraId:
        take(parsed.request_extra, data, length, id, bad);
        break;
      case kGeneralPurposeOutputId:
        take(parsed.general_purpose_output, data, length, id, bad);
        break;
      case kSetControllerGainsId:
        take(parsed.set_controller_gains, data, length, id, bad);
        break;
      case kGetControllerGainsId:
        take(parsed.get_controller_gains, data, length, id, bad);
        break;
      default:
        parsed.unknown_ids.push_back(id);
        break;
    }
  });
  if (ok) out = std::move(parsed);
  return ok;
}
}  // namespace protocol
}  // namespace kobuki_bridge
