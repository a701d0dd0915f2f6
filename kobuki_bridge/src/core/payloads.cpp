#include "kobuki_bridge/payloads.h"

#include <cstdio>

#include "kobuki_bridge/byte_io.h"
#include "kobuki_bridge/constants.h"

namespace kobuki_bridge {
namespace protocol {
namespace {
void header(ByteWriter& w, uint8_t id, uint8_t length) {
  w.u8(id);
  w.u8(length);
}

void writeVersion(std::vector<uint8_t>& out, uint8_t id, const Version& v) {
  ByteWriter w(out);
  header(w, id, Version::kLength);
  w.u8(v.patch);
  w.u8(v.minor);
  w.u8(v.major);
  w.u8(0);
}

bool readVersion(const uint8_t* data, std::size_t length, Version& v) {
  if (length != Version::kLength) return false;
  v.patch = data[0];
  v.minor = data[1];
  v.major = data[2];
  return true;
}

void writeGains(std::vector<uint8_t>& out, uint8_t id, const Gains& g) {
  ByteWriter w(out);
  header(w, id, Gains::kLength);
  w.u8(g.type);
  w.u32(g.p);
  w.u32(g.i);
  w.u32(g.d);
}

bool readGains(const uint8_t* data, std::size_t length, Gains& g) {
  if (length != Gains::kLength) return false;
  ByteReader r(data, length);
  return r.u8(g.type) && r.u32(g.p) && r.u32(g.i) && r.u32(g.d);
}
}  // namespace

void BasicSensors::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(timestamp);
  w.u8(bumper);
  w.u8(wheel_drop);
  w.u8(cliff);
  w.u16(left_encoder);
  w.u16(right_encoder);
  w.s8(left_pwm);
  w.s8(right_pwm);
  w.u8(buttons);
  w.u8(charger);
  w.u8(battery);
  w.u8(overcurrent);
}

bool BasicSensors::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u16(timestamp) && r.u8(bumper) && r.u8(wheel_drop) && r.u8(cliff) && r.u16(left_encoder) &&
         r.u16(right_encoder) && r.s8(left_pwm) && r.s8(right_pwm) && r.u8(buttons) && r.u8(charger) && r.u8(battery) &&
         r.u8(overcurrent);
}

void DockingIr::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u8(right);
  w.u8(central);
  w.u8(left);
}

bool DockingIr::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  right = data[0];
  central = data[1];
  left = data[2];
  return true;
}

void Inertial::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.s16(angle);
  w.s16(angle_rate);
  for (uint8_t b : unused) w.u8(b);
}

bool Inertial::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.s16(angle) && r.s16(angle_rate) && r.u8(unused[0]) && r.u8(unused[1]) && r.u8(unused[2]);
}

void CliffAdc::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(right);
  w.u16(central);
  w.u16(left);
}

bool CliffAdc::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u16(right) && r.u16(central) && r.u16(left);
}

void MotorCurrent::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u8(left);
  w.u8(right);
}

bool MotorCurrent::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  left = data[0];
  right = data[1];
  return true;
}

std::string Version::toString() const {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch);
}

void HardwareVersion::serialise(std::vector<uint8_t>& out) const { writeVersion(out, kId, *this); }
bool HardwareVersion::deserialise(const uint8_t* data, std::size_t length) { return readVersion(data, length, *this); }
void FirmwareVersion::serialise(std::vector<uint8_t>& out) const { writeVersion(out, kId, *this); }
bool FirmwareVersion::deserialise(const uint8_t* data, std::size_t length) { return readVersion(data, length, *this); }

RawGyro::RobotRate RawGyro::toRobotAxes(const Sample& sample) {
  RobotRate rate;
  rate.x = -sample.y * kRawGyroUnit;
  rate.y = sample.x * kRawGyroUnit;
  rate.z = sample.z * kRawGyroUnit;
  return rate;
}

void RawGyro::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, static_cast<uint8_t>(2 + 6 * samples.size()));
  w.u8(frame_id);
  w.u8(static_cast<uint8_t>(3 * samples.size()));
  for (const Sample& s : samples) {
    w.s16(s.x);
    w.s16(s.y);
    w.s16(s.z);
  }
}

bool RawGyro::deserialise(const uint8_t* data, std::size_t length) {
  ByteReader r(data, length);
  uint8_t id = 0, count = 0;
  if (!r.u8(id) || !r.u8(count) || count % 3 != 0 || length != 2u + 2u * count) return false;
  std::vector<Sample> parsed(count / 3);
  for (Sample& s : parsed)
    if (!r.s16(s.x) || !r.s16(s.y) || !r.s16(s.z)) return false;
  frame_id = id;
  samples.swap(parsed);
  return true;
}

void GeneralPurposeInput::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(digital_input);
  for (uint16_t a : analog) w.u16(a);
  for (uint8_t b : unused) w.u8(b);
}

bool GeneralPurposeInput::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  if (!r.u16(digital_input)) return false;
  for (uint16_t& a : analog)
    if (!r.u16(a)) return false;
  for (uint8_t& b : unused)
    if (!r.u8(b)) return false;
  return true;
}

std::string UniqueId::toString() const {
  char text[32];
  std::snprintf(text, sizeof(text), "%08X-%08X-%08X", static_cast<unsigned>(words[0]), static_cast<unsigned>(words[1]),
                static_cast<unsigned>(words[2]));
  return text;
}

void UniqueId::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  for (uint32_t word : words) w.u32(word);
}

bool UniqueId::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u32(words[0]) && r.u32(words[1]) && r.u32(words[2]);
}

void ControllerInfo::serialise(std::vector<uint8_t>& out) const { writeGains(out, kId, *this); }
bool ControllerInfo::deserialise(const uint8_t* data, std::size_t length) { return readGains(data, length, *this); }

void BaseControl::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.s16(speed);
  w.s16(radius);
}

bool BaseControl::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.s16(speed) && r.s16(radius);
}

void Sound::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(note);
  w.u8(duration);
}

bool Sound::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u16(note) && r.u8(duration);
}

void SoundSequence::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u8(sequence);
}

bool SoundSequence::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  sequence = data[0];
  return true;
}

void RequestExtra::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(flags);
}

bool RequestExtra::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u16(flags);
}

void GeneralPurposeOutput::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u16(flags);
}

bool GeneralPurposeOutput::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  ByteReader r(data, length);
  return r.u16(flags);
}

void SetControllerGains::serialise(std::vector<uint8_t>& out) const { writeGains(out, kId, *this); }
bool SetControllerGains::deserialise(const uint8_t* data, std::size_t length) { return readGains(data, length, *this); }

void GetControllerGains::serialise(std::vector<uint8_t>& out) const {
  ByteWriter w(out);
  header(w, kId, kLength);
  w.u8(unused);
}

bool GetControllerGains::deserialise(const uint8_t* data, std::size_t length) {
  if (length != kLength) return false;
  unused = data[0];
  return true;
}
}  // namespace protocol
}  // namespace kobuki_bridge
