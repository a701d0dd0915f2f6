#pragma once
// Reads typed values from a libFuzzer input, front to back; past the end every value is zero, so a target
// never has to check the length (libFuzzer's own FuzzedDataProvider is not in every clang package).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace kinect_vo {
namespace fuzz {

class FuzzInput {
 public:
  FuzzInput(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  template <typename T>
  T take() {
    T value{};
    const std::size_t n = std::min(sizeof(T), size_ - offset_);
    std::memcpy(&value, data_ + offset_, n);
    offset_ += n;
    return value;
  }
  /// At most `max` bytes (fewer when the input runs out).
  std::vector<uint8_t> bytes(std::size_t max) {
    const std::size_t n = std::min(max, size_ - offset_);
    std::vector<uint8_t> out(data_ + offset_, data_ + offset_ + n);
    offset_ += n;
    return out;
  }
  std::string text(std::size_t max) {
    const std::vector<uint8_t> b = bytes(max);
    return std::string(b.begin(), b.end());
  }
  std::vector<uint8_t> rest() { return bytes(size_ - offset_); }
  std::size_t remaining() const { return size_ - offset_; }

 private:
  const uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

}  // namespace fuzz
}  // namespace kinect_vo
