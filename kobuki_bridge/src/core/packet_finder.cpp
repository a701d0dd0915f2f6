#include "kobuki_bridge/packet_finder.h"

#include "kobuki_bridge/constants.h"
#include "kobuki_bridge/packet.h"

namespace kobuki_bridge {
namespace protocol {
namespace {
// A payload must hold at least one sub-payload header; shorter "packets" are false headers.
constexpr std::size_t kMinPayloadSize = 2;
// Compact the buffer once this many consumed bytes sit in front of it [bytes].
constexpr std::size_t kCompactThreshold = 4096;
}  // namespace

PacketFinder::PacketFinder(bool require_well_formed) : require_well_formed_(require_well_formed) {}

void PacketFinder::push(const uint8_t* data, std::size_t size) {
  if (start_ >= kCompactThreshold || (start_ > 0 && start_ == buffer_.size())) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
  buffer_.insert(buffer_.end(), data, data + size);
}

void PacketFinder::discard(std::size_t count, bool count_as_garbage) {
  start_ += count;
  if (count_as_garbage) stats_.discarded_bytes += count;
}

bool PacketFinder::next(std::vector<uint8_t>& payload) {
  for (;;) {
    // SeekingHeader: skip to the first 0xAA followed by 0x55 (or a trailing lone 0xAA).
    std::size_t pos = start_;
    const std::size_t end = buffer_.size();
    while (pos < end && !(buffer_[pos] == kHeader0 && (pos + 1 == end || buffer_[pos + 1] == kHeader1))) ++pos;
    discard(pos - start_, true);
    if (end - start_ < kPreambleSize) return false;  // header incomplete or length byte still missing

    const std::size_t length = buffer_[start_ + 2];
    if (length < kMinPayloadSize) {
      ++stats_.malformed_packets;
      discard(2, true);
      continue;
    }
    const std::size_t total = kPreambleSize + length + kChecksumSize;
    if (end - start_ < total) return false;  // ReadingPayload: wait for the rest

    const uint8_t* body = buffer_.data() + start_ + kPreambleSize;
    if (checksum(body, length) != body[length]) {
      ++stats_.checksum_errors;
      discard(2, true);  // rescan right after the false header
      continue;
    }
    if (require_well_formed_ && !isWellFormed(body, length)) {
      ++stats_.malformed_packets;
      discard(2, true);
      continue;
    }
    payload.assign(body, body + length);
    discard(total, false);
    ++stats_.packets;
    return true;
  }
}

std::size_t PacketFinder::bytesNeeded() const {
  const std::size_t available = buffer_.size() - start_;
  switch (state()) {
    case State::SeekingHeader:
    case State::ReadingLength:
      return 1;
    case State::ReadingPayload: {
      const std::size_t total = kPreambleSize + buffer_[start_ + 2] + kChecksumSize;
      return total > available ? total - available : 0;
    }
  }
  return 1;
}

PacketFinder::State PacketFinder::state() const {
  const std::size_t available = buffer_.size() - start_;
  if (available >= 2 && buffer_[start_] == kHeader0 && buffer_[start_ + 1] == kHeader1)
    return available >= kPreambleSize ? State::ReadingPayload : State::ReadingLength;
  return State::SeekingHeader;
}

void PacketFinder::reset() {
  buffer_.clear();
  start_ = 0;
}
}  // namespace protocol
}  // namespace kobuki_bridge
