// Little-endian byte writer and bounds-checked reader used by the sub-payload structs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace kobuki_bridge {
namespace protocol {
/// Appends little-endian integers to a byte vector it does not own.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<uint8_t>& out) : out_(out) {}
  void u8(uint8_t value) { out_.push_back(value); }
  void s8(int8_t value) { out_.push_back(static_cast<uint8_t>(value)); }
  void u16(uint16_t value) {
    out_.push_back(static_cast<uint8_t>(value & 0xFF));
    out_.push_back(static_cast<uint8_t>(value >> 8));
  }
  void s16(int16_t value) { u16(static_cast<uint16_t>(value)); }
  void u32(uint32_t value) {
    for (int shift = 0; shift < 32; shift += 8) out_.push_back(static_cast<uint8_t>((value >> shift) & 0xFF));
  }

 private:
  std::vector<uint8_t>& out_;
};

/// Reads little-endian integers from a borrowed buffer; every read past the end fails and
/// leaves the output untouched, so a short buffer can never be over-read.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool u8(uint8_t& value) {
    if (remaining() < 1) return false;
    value = data_[pos_++];
    return true;
  }
  bool s8(int8_t& value) {
    uint8_t raw = 0;
    if (!u8(raw)) return false;
    value = static_cast<int8_t>(raw);
    return true;
  }
  bool u16(uint16_t& value) {
    if (remaining() < 2) return false;
    value = static_cast<uint16_t>(data_[pos_] | (data_[pos_ + 1] << 8));
    pos_ += 2;
    return true;
  }
  bool s16(int16_t& value) {
    uint16_t raw = 0;
    if (!u16(raw)) return false;
    value = static_cast<int16_t>(raw);
    return true;
  }
  bool u32(uint32_t& value) {
    if (remaining() < 4) return false;
    value = 0;
    for (int i = 3; i >= 0; --i) value = (value << 8) | data_[pos_ + static_cast<std::size_t>(i)];
    pos_ += 4;
    return true;
  }
  bool skip(std::size_t count) {
    if (remaining() < count) return false;
    pos_ += count;
    return true;
  }
  std::size_t remaining() const { return size_ - pos_; }

 private:
  const uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};
}  // namespace protocol
}  // namespace kobuki_bridge
