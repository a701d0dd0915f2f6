// libFuzzer target: arbitrary bytes, delivered in arbitrary chunk sizes, through the packet finder,
// both payload parsers and the odometry. Besides the sanitizers it checks the finder's contract.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "kobuki_bridge/constants.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/packet.h"
#include "kobuki_bridge/packet_finder.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::protocol;

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}

void checkPayload(const std::vector<uint8_t>& payload, DiffDriveOdometry& odometry) {
  require(payload.size() >= 2 && payload.size() <= kMaxPayloadSize);
  require(isWellFormed(payload.data(), payload.size()));

  Feedback feedback;
  require(parseFeedback(payload.data(), payload.size(), feedback));
  // Whatever parsed must serialise into a payload that parses to the same thing.
  std::vector<uint8_t> again;
  feedback.serialise(again);
  if (again.size() <= kMaxPayloadSize) {
    Feedback back;
    require(parseFeedback(again.data(), again.size(), back));
    std::vector<uint8_t> twice;
    back.serialise(twice);
    require(twice == again);
    // A rebuilt packet must be found again, alone and whole.
    if (again.size() >= 2) {
      PacketFinder finder;
      const std::vector<uint8_t> packet = buildPacket(again);
      finder.push(packet.data(), packet.size());
      std::vector<uint8_t> found;
      require(finder.next(found) && found == again && finder.buffered() == 0);
    }
  }

  Commands commands;
  require(parseCommands(payload.data(), payload.size(), commands));

  if (feedback.basic_sensors) {
    OdometrySample sample;
    sample.timestamp = feedback.basic_sensors->timestamp;
    sample.left_encoder = feedback.basic_sensors->left_encoder;
    sample.right_encoder = feedback.basic_sensors->right_encoder;
    if (feedback.inertial) {
      sample.has_gyro = true;
      sample.gyro_angle = feedback.inertial->angle * kInertialAngleUnit;
      sample.gyro_rate = feedback.inertial->angle_rate * kInertialAngleUnit;
    }
    odometry.update(sample);
    require(std::isfinite(odometry.pose().x) && std::isfinite(odometry.pose().y) &&
            std::isfinite(odometry.pose().theta) && std::fabs(odometry.pose().theta) <= M_PI);
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  // The first byte picks the chunk size, so short reads split packets everywhere.
  const std::size_t chunk = 1 + data[0] % 64;
  PacketFinder finder(data[0] & 0x80);
  DiffDriveOdometry odometry;
  std::vector<uint8_t> payload;
  std::size_t returned_bytes = 0;
  for (std::size_t pos = 1; pos < size; pos += chunk) {
    const std::size_t n = std::min(chunk, size - pos);
    finder.push(data + pos, n);
    while (finder.next(payload)) {
      returned_bytes += payload.size() + kPreambleSize + kChecksumSize;
      require(isWellFormed(payload.data(), payload.size()) || !(data[0] & 0x80));
      if (isWellFormed(payload.data(), payload.size())) checkPayload(payload, odometry);
    }
    // Never more than one incomplete candidate is held: no unbounded buffering, no stall.
    require(finder.buffered() < kPreambleSize + kMaxPayloadSize + kChecksumSize);
    require(finder.bytesNeeded() >= 1);
  }
  // Bytes in = packets out + discarded + still buffered.
  const auto& stats = finder.statistics();
  require(returned_bytes + stats.discarded_bytes + finder.buffered() == size - 1);
  return 0;
}
