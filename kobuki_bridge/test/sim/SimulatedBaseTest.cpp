// The simulated base: the bytes it streams, the requests it answers, its motion and its faults.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/sim/simulated_base.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::protocol;

namespace {
sim::SimConfig exactConfig() {
  sim::SimConfig c;
  c.wheel_slip = c.rotation_slip = c.slip_noise = 0.0;
  c.gyro_bias = c.gyro_noise = 0.0;
  return c;
}

// Steps once and parses the single packet it must produce.
Feedback stepAndParse(sim::SimulatedBase& base) {
  const std::vector<uint8_t> bytes = base.step(0.02);
  PacketFinder finder;
  finder.push(bytes.data(), bytes.size());
  std::vector<uint8_t> payload;
  Feedback f;
  EXPECT_TRUE(finder.next(payload));
  EXPECT_TRUE(parseFeedback(payload.data(), payload.size(), f));
  EXPECT_EQ(finder.buffered(), 0u);
  return f;
}

void send(sim::SimulatedBase& base, const Commands& commands) {
  std::vector<uint8_t> payload;
  commands.serialise(payload);
  const std::vector<uint8_t> packet = buildPacket(payload);
  // deliver in two pieces, as a serial line may
  base.receive(packet.data(), 3);
  base.receive(packet.data() + 3, packet.size() - 3);
}
}  // namespace

TEST(SimulatedBaseTest, StreamsTheFeedbackSubPayloadsWithAWrappingClock) {
  sim::SimulatedBase base;
  const Feedback first = stepAndParse(base);
  ASSERT_TRUE(first.basic_sensors && first.inertial && first.raw_gyro && first.cliff_adc && first.motor_current &&
              first.docking_ir && first.general_purpose_input);
  EXPECT_FALSE(first.firmware_version);  // only on request
  EXPECT_EQ(first.raw_gyro->samples.size(), 2u);
  EXPECT_EQ(first.basic_sensors->battery, 162);
  uint16_t last = first.basic_sensors->timestamp;
  bool wrapped = false;
  for (int i = 0; i < 100; ++i) {
    const Feedback f = stepAndParse(base);
    EXPECT_EQ(static_cast<uint16_t>(f.basic_sensors->timestamp - last), 20);
    wrapped = wrapped || f.basic_sensors->timestamp < last;
    last = f.basic_sensors->timestamp;
  }
  EXPECT_TRUE(wrapped);  // starts at 65000 ms
}

TEST(SimulatedBaseTest, AnswersVersionAndIdRequestsOnce) {
  sim::SimulatedBase base;
  Commands c;
  c.request_extra =
      RequestExtra{RequestExtra::kHardwareVersion | RequestExtra::kFirmwareVersion | RequestExtra::kUniqueId};
  send(base, c);
  const Feedback f = stepAndParse(base);
  ASSERT_TRUE(f.hardware_version && f.firmware_version && f.unique_id);
  EXPECT_EQ(f.hardware_version->toString(), "1.0.4");
  EXPECT_EQ(f.firmware_version->toString(), "1.2.0");
  EXPECT_EQ(f.unique_id->words[0], base.config().unique_id[0]);
  const Feedback g = stepAndParse(base);
  EXPECT_FALSE(g.firmware_version);

  Commands only_fw;
  only_fw.request_extra = RequestExtra{RequestExtra::kFirmwareVersion};
  send(base, only_fw);
  const Feedback h = stepAndParse(base);
  EXPECT_TRUE(h.firmware_version);
  EXPECT_FALSE(h.hardware_version);
}

TEST(SimulatedBaseTest, StoresAndReportsControllerGains) {
  sim::SimulatedBase base;
  Commands set;
  set.set_controller_gains = SetControllerGains();
  set.set_controller_gains->type = 1;
  set.set_controller_gains->p = 100000;
  set.set_controller_gains->i = 100;
  set.set_controller_gains->d = 2000;
  set.get_controller_gains = GetControllerGains{};
  send(base, set);
  const Feedback f = stepAndParse(base);
  ASSERT_TRUE(f.controller_info);
  EXPECT_EQ(f.controller_info->p, 100000u);
  EXPECT_EQ(f.controller_info->d, 2000u);
}

TEST(SimulatedBaseTest, IntegratesCommandedWheelSpeedsIntoTicksAndPose) {
  sim::SimulatedBase base(exactConfig());
  const Feedback start = stepAndParse(base);
  Commands c;
  c.base_control = BaseControl{200, 0};
  send(base, c);
  Feedback f;
  for (int i = 0; i < 100; ++i) f = stepAndParse(base);
  const int left = wrappedDelta(f.basic_sensors->left_encoder, start.basic_sensors->left_encoder);
  const int right = wrappedDelta(f.basic_sensors->right_encoder, start.basic_sensors->right_encoder);
  const double ticks_per_metre = kTicksPerWheelRevolution / (2.0 * M_PI * kWheelRadius);
  // 2 s at 0.2 m/s, less the 50 ms motor lag
  EXPECT_NEAR(left / ticks_per_metre, 0.4 - 0.2 * 0.05, 0.003);
  EXPECT_EQ(left, right);
  EXPECT_NEAR(base.truePose().x, left / ticks_per_metre, 0.001);
  EXPECT_NEAR(base.trueTwist().linear, 0.2, 1e-3);

  // rotate in place counter-clockwise at 1 rad/s (speed = b/2 * omega = 115 mm/s)
  c.base_control = BaseControl{115, 1};
  send(base, c);
  const double angle_before = f.inertial->angle * kInertialAngleUnit;
  for (int i = 0; i < 50; ++i) f = stepAndParse(base);
  EXPECT_NEAR(base.trueTwist().angular, 1.0, 0.01);
  const double turned = normalizeAngle(f.inertial->angle * kInertialAngleUnit - angle_before);
  EXPECT_NEAR(turned, 1.0 - 0.05, 0.03);
  EXPECT_NEAR(f.inertial->angle_rate * kInertialAngleUnit, 1.0, 0.01);
  // raw gyro z carries the same rate, in 0.00875 deg/s digits
  EXPECT_NEAR(f.raw_gyro->samples[0].z * kRawGyroUnit, 1.0, 0.01);
}

TEST(SimulatedBaseTest, SlipMakesTheGroundMoveLessThanTheWheels) {
  sim::SimConfig config = exactConfig();
  config.wheel_slip = 0.05;
  sim::SimulatedBase base(config);
  const Feedback start = stepAndParse(base);
  Commands c;
  c.base_control = BaseControl{300, 0};
  send(base, c);
  Feedback f;
  for (int i = 0; i < 100; ++i) f = stepAndParse(base);
  const double ticks_per_metre = kTicksPerWheelRevolution / (2.0 * M_PI * kWheelRadius);
  const double wheel = wrappedDelta(f.basic_sensors->left_encoder, start.basic_sensors->left_encoder) / ticks_per_metre;
  EXPECT_NEAR(base.truePose().x, 0.95 * wheel, 0.002);
}

TEST(SimulatedBaseTest, GyroBiasTurnsTheReportedHeadingOfAStillBase) {
  sim::SimConfig config = exactConfig();
  config.gyro_bias = 0.01;
  sim::SimulatedBase base(config);
  const Feedback start = stepAndParse(base);
  Feedback f;
  for (int i = 0; i < 500; ++i) f = stepAndParse(base);
  EXPECT_NEAR(normalizeAngle((f.inertial->angle - start.inertial->angle) * kInertialAngleUnit), 0.01 * 10.0, 0.002);
  EXPECT_EQ(base.truePose().theta, 0.0);
}

TEST(SimulatedBaseTest, ReportsHazards) {
  sim::SimulatedBase base;
  base.setHazards(BasicSensors::kBumperCentre, BasicSensors::kCliffLeft, BasicSensors::kWheelDropRight);
  const Feedback f = stepAndParse(base);
  EXPECT_EQ(f.basic_sensors->bumper, BasicSensors::kBumperCentre);
  EXPECT_EQ(f.basic_sensors->cliff, BasicSensors::kCliffLeft);
  EXPECT_EQ(f.basic_sensors->wheel_drop, BasicSensors::kWheelDropRight);
  EXPECT_LT(f.cliff_adc->left, 1000);
}

TEST(SimulatedBaseTest, ShuffledAndUnknownSubPayloadsStillParse) {
  sim::SimConfig config;
  config.shuffle_subpayloads = true;
  config.unknown_subpayload = true;
  sim::SimulatedBase base(config);
  for (int i = 0; i < 20; ++i) {
    const Feedback f = stepAndParse(base);
    EXPECT_TRUE(f.basic_sensors && f.inertial);
    EXPECT_EQ(f.unknown_ids, std::vector<uint8_t>{99});
  }
}

TEST(SimulatedBaseTest, InjectsFaultsThatTheFinderSurvives) {
  sim::SimConfig config;
  config.corrupt_probability = 0.15;
  config.truncate_probability = 0.15;
  config.garbage_probability = 0.15;
  config.seed = 7;
  sim::SimulatedBase base(config);
  PacketFinder finder;
  std::vector<uint8_t> payload;
  int parsed = 0;
  const int kPackets = 2000;
  for (int i = 0; i < kPackets; ++i) {
    const std::vector<uint8_t> bytes = base.step(0.02);
    finder.push(bytes.data(), bytes.size());
    while (finder.next(payload)) {
      Feedback f;
      if (parseFeedback(payload.data(), payload.size(), f) && f.basic_sensors) ++parsed;
    }
  }
  const auto& s = base.statistics();
  EXPECT_GT(s.packets_corrupted, 200u);
  EXPECT_GT(s.packets_truncated, 200u);
  EXPECT_GT(s.garbage_bursts, 200u);
  EXPECT_GT(finder.statistics().checksum_errors, 200u);
  // Packets lost: only the damaged ones (about 28 %), never their intact neighbours.
  const double damaged = static_cast<double>(s.packets_corrupted + s.packets_truncated) / kPackets;
  EXPECT_GE(parsed, static_cast<int>(kPackets * (1.0 - damaged)) - 10);
  EXPECT_LE(parsed, kPackets);
}

TEST(SimulatedBaseTest, GarbledCommandsAreIgnored) {
  sim::SimulatedBase base;
  const std::vector<uint8_t> garbage{0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x00, 0x00, 0x00};  // bad checksum
  base.receive(garbage.data(), garbage.size());
  EXPECT_EQ(base.lastCommand().speed, 0);
  EXPECT_EQ(base.statistics().bad_command_packets, 1u);
}

// The documented worst case: no firmware-side command timeout. The base keeps its last command for as
// long as no other comes, so every stop the rostests see is the host's doing.
TEST(SimulatedBaseTest, KeepsTheLastCommandWhenCommandsStop) {
  sim::SimulatedBase base(exactConfig());
  Commands c;
  c.base_control = BaseControl();
  c.base_control->speed = 200;
  send(base, c);
  for (int i = 0; i < 500; ++i)  // 10 s without a command
    base.step(0.02);
  EXPECT_NEAR(base.trueTwist().linear, 0.2, 1e-9);
  EXPECT_NEAR(base.truePose().x, 2.0, 0.02);
  EXPECT_EQ(base.lastCommand().speed, 200);
}
