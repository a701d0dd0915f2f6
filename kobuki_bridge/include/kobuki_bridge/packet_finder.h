// Finds packets in a byte stream that may be corrupted, truncated or interleaved with garbage.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace kobuki_bridge {
namespace protocol {
/// A state machine over a buffered byte stream: SeekingHeader -> ReadingLength ->
/// ReadingPayload (payload + checksum). A candidate is accepted only with a matching checksum
/// and (optionally) a well-formed sub-payload chain. A rejected candidate discards only its two
/// header bytes and the scan resumes right after them, so a real packet hidden inside the bytes
/// of a false or truncated one is still found, and a valid packet never consumes bytes beyond its
/// own end.
class PacketFinder {
 public:
  enum class State {
    SeekingHeader,   ///< looking for 0xAA 0x55
    ReadingLength,   ///< have the header, waiting for the length byte
    ReadingPayload,  ///< have header and length, waiting for payload and checksum
  };

  struct Statistics {
    uint64_t packets = 0;            ///< valid packets returned
    uint64_t checksum_errors = 0;    ///< candidates with a wrong checksum
    uint64_t malformed_packets = 0;  ///< right checksum, broken sub-payload chain or length < 2
    uint64_t discarded_bytes = 0;    ///< bytes dropped while seeking a header (including false headers)
  };

  /// require_well_formed: also reject payloads whose sub-payload chain does not add up, which
  /// catches most of the 1-in-256 corruptions that pass the XOR checksum.
  explicit PacketFinder(bool require_well_formed = true);

  /// Appends received bytes [size bytes]; they are copied.
  void push(const uint8_t* data, std::size_t size);

  /// Extracts the next valid packet, copying its payload (without framing) into payload.
  /// Returns false when the buffered bytes hold no complete valid packet; call again after push.
  bool next(std::vector<uint8_t>& payload);

  /// Bytes still missing for the candidate being assembled [bytes]; 1 while seeking a header.
  /// A reader may ask the device for exactly this many bytes after a short read.
  std::size_t bytesNeeded() const;

  State state() const;
  std::size_t buffered() const { return buffer_.size() - start_; }
  const Statistics& statistics() const { return stats_; }

  /// Drops every buffered byte (after a reconnect); statistics are kept.
  void reset();

 private:
  void discard(std::size_t count, bool count_as_garbage);

  bool require_well_formed_;
  std::vector<uint8_t> buffer_;
  std::size_t start_ = 0;  ///< first unconsumed byte in buffer_
  Statistics stats_;
};
}  // namespace protocol
}  // namespace kobuki_bridge
