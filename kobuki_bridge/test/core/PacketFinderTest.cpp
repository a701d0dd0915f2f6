// The packet finder on clean, split, corrupted, truncated and garbage-laden streams.
#include <gtest/gtest.h>

#include <random>

#include "kobuki_bridge/packet.h"
#include "kobuki_bridge/packet_finder.h"

using namespace kobuki_bridge::protocol;

namespace {
std::vector<uint8_t> feedbackPacket(uint16_t timestamp) {
  Feedback f;
  f.basic_sensors = BasicSensors();
  f.basic_sensors->timestamp = timestamp;
  f.basic_sensors->left_encoder = static_cast<uint16_t>(timestamp * 3);
  f.inertial = Inertial();
  f.inertial->angle = static_cast<int16_t>(timestamp);
  std::vector<uint8_t> payload;
  f.serialise(payload);
  return buildPacket(payload);
}

std::vector<std::vector<uint8_t>> drain(PacketFinder& finder) {
  std::vector<std::vector<uint8_t>> payloads;
  std::vector<uint8_t> payload;
  while (finder.next(payload)) payloads.push_back(payload);
  return payloads;
}

uint16_t timestampOf(const std::vector<uint8_t>& payload) {
  Feedback f;
  EXPECT_TRUE(parseFeedback(payload.data(), payload.size(), f));
  return f.basic_sensors ? f.basic_sensors->timestamp : 0xFFFF;
}

void push(PacketFinder& finder, const std::vector<uint8_t>& bytes) { finder.push(bytes.data(), bytes.size()); }
}  // namespace

TEST(PacketFinderTest, FindsOnePacketAndReturnsItsPayload) {
  PacketFinder finder;
  const auto packet = feedbackPacket(42);
  push(finder, packet);
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0], std::vector<uint8_t>(packet.begin() + 3, packet.end() - 1));
  EXPECT_EQ(finder.buffered(), 0u);
  EXPECT_EQ(finder.statistics().packets, 1u);
  EXPECT_EQ(finder.statistics().discarded_bytes, 0u);
}

TEST(PacketFinderTest, ByteByByteFeedWalksTheStatesAndCountsMissingBytes) {
  PacketFinder finder;
  const auto packet = feedbackPacket(7);
  std::vector<uint8_t> payload;
  EXPECT_EQ(finder.state(), PacketFinder::State::SeekingHeader);
  for (std::size_t i = 0; i + 1 < packet.size(); ++i) {
    finder.push(&packet[i], 1);
    EXPECT_FALSE(finder.next(payload)) << "byte " << i;
    if (i == 1) {
      EXPECT_EQ(finder.state(), PacketFinder::State::ReadingLength);
    }
    if (i >= 2) {
      EXPECT_EQ(finder.state(), PacketFinder::State::ReadingPayload);
      EXPECT_EQ(finder.bytesNeeded(), packet.size() - i - 1);
    }
  }
  finder.push(&packet.back(), 1);
  ASSERT_TRUE(finder.next(payload));
  EXPECT_EQ(timestampOf(payload), 7);
}

TEST(PacketFinderTest, NeverConsumesBytesOfTheNextPacket) {
  PacketFinder finder;
  auto stream = feedbackPacket(1);
  const auto second = feedbackPacket(2);
  stream.insert(stream.end(), second.begin(), second.begin() + 5);  // next packet's first 5 bytes
  push(finder, stream);
  std::vector<uint8_t> payload;
  ASSERT_TRUE(finder.next(payload));
  EXPECT_EQ(finder.buffered(), 5u);
  EXPECT_FALSE(finder.next(payload));
  finder.push(second.data() + 5, second.size() - 5);
  ASSERT_TRUE(finder.next(payload));
  EXPECT_EQ(timestampOf(payload), 2);
}

TEST(PacketFinderTest, BadChecksumCostsOnlyThatPacket) {
  PacketFinder finder;
  auto bad = feedbackPacket(10);
  bad[8] ^= 0x40;  // flip a payload bit
  std::vector<uint8_t> stream = feedbackPacket(9);
  stream.insert(stream.end(), bad.begin(), bad.end());
  const auto good = feedbackPacket(11);
  stream.insert(stream.end(), good.begin(), good.end());
  push(finder, stream);
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(timestampOf(found[0]), 9);
  EXPECT_EQ(timestampOf(found[1]), 11);
  EXPECT_EQ(finder.statistics().checksum_errors, 1u);
}

TEST(PacketFinderTest, TruncatedPacketDoesNotSwallowTheNextOne) {
  // A packet cut short: its length byte makes the finder wait for bytes that belong to the next
  // packet; the checksum fails and the rescan after the false header finds the next packet.
  PacketFinder finder;
  const auto cut = feedbackPacket(20);
  std::vector<uint8_t> stream(cut.begin(), cut.begin() + 9);
  const auto next = feedbackPacket(21);
  stream.insert(stream.end(), next.begin(), next.end());
  const auto after = feedbackPacket(22);
  stream.insert(stream.end(), after.begin(), after.end());
  push(finder, stream);
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(timestampOf(found[0]), 21);
  EXPECT_EQ(timestampOf(found[1]), 22);
}

TEST(PacketFinderTest, TruncatedPacketAtTheEndOfAChunkWaitsThenResyncs) {
  PacketFinder finder;
  const auto cut = feedbackPacket(30);
  push(finder, std::vector<uint8_t>(cut.begin(), cut.begin() + 12));
  std::vector<uint8_t> payload;
  EXPECT_FALSE(finder.next(payload));
  EXPECT_EQ(finder.state(), PacketFinder::State::ReadingPayload);
  // The following packets arrive in small chunks.
  std::vector<uint8_t> rest = feedbackPacket(31);
  const auto more = feedbackPacket(32);
  rest.insert(rest.end(), more.begin(), more.end());
  std::vector<uint16_t> stamps;
  for (std::size_t i = 0; i < rest.size(); i += 3) {
    finder.push(rest.data() + i, std::min<std::size_t>(3, rest.size() - i));
    while (finder.next(payload)) stamps.push_back(timestampOf(payload));
  }
  EXPECT_EQ(stamps, (std::vector<uint16_t>{31, 32}));
}

TEST(PacketFinderTest, GarbageAndFalseHeadersAreSkipped) {
  PacketFinder finder;
  std::vector<uint8_t> stream{0x00, 0xAA, 0xAA, 0x55, 0xFF, 0x13, 0x55, 0xAA};  // false header claims 255 bytes
  const auto p1 = feedbackPacket(40);
  stream.insert(stream.end(), p1.begin(), p1.end());
  stream.insert(stream.end(), {0xAA, 0x55, 0x00, 0x00});        // empty packet: not a real one
  stream.insert(stream.end(), {0xAA, 0x55, 0x01, 0x07, 0x06});  // one-byte payload: no sub-payload fits
  const auto p2 = feedbackPacket(41);
  stream.insert(stream.end(), p2.begin(), p2.end());
  // pad so the 255-byte false candidate can be evaluated (and rejected)
  stream.insert(stream.end(), 300, 0x00);
  push(finder, stream);
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(timestampOf(found[0]), 40);
  EXPECT_EQ(timestampOf(found[1]), 41);
  EXPECT_GE(finder.statistics().checksum_errors + finder.statistics().malformed_packets, 3u);
}

TEST(PacketFinderTest, ChecksumCollisionWithBrokenChainIsRejected) {
  // Correct checksum, but the sub-payload lengths do not add up: a corruption the XOR misses.
  std::vector<uint8_t> payload{0x01, 0x05, 1, 2, 3};  // claims 5 data bytes, has 3
  PacketFinder strict;
  push(strict, buildPacket(payload));
  std::vector<uint8_t> out;
  EXPECT_FALSE(strict.next(out));
  EXPECT_EQ(strict.statistics().malformed_packets, 1u);

  PacketFinder lenient(false);
  push(lenient, buildPacket(payload));
  EXPECT_TRUE(lenient.next(out));
}

TEST(PacketFinderTest, HeaderBytesInsideAPayloadDoNotConfuseIt) {
  std::vector<uint8_t> payload{200, 4, 0xAA, 0x55, 0x02, 0x00};
  BasicSensors b;
  b.timestamp = 0x55AA;
  b.serialise(payload);
  PacketFinder finder;
  push(finder, buildPacket(payload));
  push(finder, feedbackPacket(50));
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0], payload);
  EXPECT_EQ(timestampOf(found[1]), 50);
}

TEST(PacketFinderTest, ResetDropsPartialData) {
  PacketFinder finder;
  const auto p = feedbackPacket(60);
  push(finder, std::vector<uint8_t>(p.begin(), p.begin() + 6));
  finder.reset();
  EXPECT_EQ(finder.buffered(), 0u);
  push(finder, feedbackPacket(61));
  const auto found = drain(finder);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(timestampOf(found[0]), 61);
}

TEST(PacketFinderTest, RandomlyCorruptedStreamLosesOnlyDamagedPackets) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<double> chance(0.0, 1.0);
  std::vector<uint8_t> stream;
  std::vector<uint16_t> intact;
  const int kPackets = 5000;
  for (int i = 0; i < kPackets; ++i) {
    auto packet = feedbackPacket(static_cast<uint16_t>(i));
    const double roll = chance(rng);
    if (roll < 0.1)
      packet[static_cast<std::size_t>(byte(rng)) % packet.size()] ^= static_cast<uint8_t>(1 + byte(rng) % 255);
    else if (roll < 0.2)
      packet.resize(1 + static_cast<std::size_t>(byte(rng)) % (packet.size() - 1));
    else
      intact.push_back(static_cast<uint16_t>(i));
    if (chance(rng) < 0.1)
      for (int g = byte(rng) % 8; g > 0; --g)
        stream.push_back(static_cast<uint8_t>(chance(rng) < 0.3 ? 0xAA : byte(rng)));
    stream.insert(stream.end(), packet.begin(), packet.end());
  }
  PacketFinder finder;
  std::vector<uint16_t> found;
  std::vector<uint8_t> payload;
  for (std::size_t i = 0; i < stream.size(); i += 64) {
    finder.push(stream.data() + i, std::min<std::size_t>(64, stream.size() - i));
    while (finder.next(payload)) {
      Feedback f;
      if (parseFeedback(payload.data(), payload.size(), f) && f.basic_sensors)
        found.push_back(f.basic_sensors->timestamp);
    }
  }
  std::size_t recovered = 0;
  std::size_t j = 0;
  for (uint16_t t : intact) {
    while (j < found.size() && found[j] < t) ++j;
    if (j < found.size() && found[j] == t) ++recovered;
  }
  // Only a checksum collision of a damaged packet (about 1 in 256, most then caught by the chain
  // check) could cost an intact neighbour.
  EXPECT_GE(recovered + 3, intact.size());
  EXPECT_LE(found.size(), intact.size() + 3);
  EXPECT_GT(intact.size(), static_cast<std::size_t>(kPackets * 0.75));
}
