// Framing, byte-exact packets from the reference examples, and every sub-payload's round trip.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/packet.h"
#include "kobuki_bridge/velocity_command.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::protocol;

namespace {
std::vector<uint8_t> commandPacket(const BaseControl& command) {
  std::vector<uint8_t> payload;
  command.serialise(payload);
  return buildPacket(payload);
}
}  // namespace

TEST(PacketTest, ForwardHundredMillimetresPerSecondIsByteExact) {
  const std::vector<uint8_t> expected{0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x00, 0x00, 0x67};
  EXPECT_EQ(commandPacket(velocityToBaseControl(0.1, 0.0)), expected);
}

TEST(PacketTest, StopIsByteExact) {
  const std::vector<uint8_t> expected{0xAA, 0x55, 0x06, 0x01, 0x04, 0x00, 0x00, 0x00, 0x00, 0x03};
  EXPECT_EQ(commandPacket(velocityToBaseControl(0.0, 0.0)), expected);
}

TEST(PacketTest, RotateCounterClockwiseHalfRadianPerSecondIsByteExact) {
  const std::vector<uint8_t> expected{0xAA, 0x55, 0x06, 0x01, 0x04, 0x39, 0x00, 0x01, 0x00, 0x3B};
  EXPECT_EQ(commandPacket(velocityToBaseControl(0.0, 0.5)), expected);
}

TEST(PacketTest, ChecksumIsXorOfLengthAndPayload) {
  const std::vector<uint8_t> payload{0x01, 0x04, 0x39, 0x00, 0x01, 0x00};
  EXPECT_EQ(checksum(payload.data(), payload.size()), 0x3B);
  EXPECT_EQ(checksum(nullptr, 0), 0x00);
}

TEST(PacketTest, BuildPacketRejectsOversizedPayload) {
  EXPECT_THROW(buildPacket(std::vector<uint8_t>(256, 0)), std::length_error);
  EXPECT_NO_THROW(buildPacket(std::vector<uint8_t>(255, 0)));
}

TEST(PacketTest, BasicSensorsLayoutIsLittleEndianInDocumentedOrder) {
  BasicSensors b;
  b.timestamp = 0x1234;
  b.bumper = 0x02;
  b.wheel_drop = 0x01;
  b.cliff = 0x04;
  b.left_encoder = 0xABCD;
  b.right_encoder = 0x0102;
  b.left_pwm = -5;
  b.right_pwm = 7;
  b.buttons = 0x04;
  b.charger = 6;
  b.battery = 162;
  b.overcurrent = 0x02;
  std::vector<uint8_t> bytes;
  b.serialise(bytes);
  const std::vector<uint8_t> expected{0x01, 15,   0x34, 0x12, 0x02, 0x01, 0x04, 0xCD, 0xAB,
                                      0x02, 0x01, 0xFB, 0x07, 0x04, 6,    162,  0x02};
  EXPECT_EQ(bytes, expected);
}

TEST(PacketTest, InertialAngleIsSignedHundredthsOfDegree) {
  // -90.00 deg = -9000 = 0xDCD8, rate 12.34 deg/s = 1234 = 0x04D2.
  const std::vector<uint8_t> data{0xD8, 0xDC, 0xD2, 0x04, 0, 0, 0};
  Inertial in;
  ASSERT_TRUE(in.deserialise(data.data(), data.size()));
  EXPECT_EQ(in.angle, -9000);
  EXPECT_EQ(in.angle_rate, 1234);
  EXPECT_FALSE(in.deserialise(data.data(), 6));
}

TEST(PacketTest, VersionsAreFourBytesPatchMinorMajorZero) {
  const std::vector<uint8_t> data{4, 1, 1, 0};
  FirmwareVersion fw;
  ASSERT_TRUE(fw.deserialise(data.data(), data.size()));
  EXPECT_EQ(fw.major, 1);
  EXPECT_EQ(fw.minor, 1);
  EXPECT_EQ(fw.patch, 4);
  EXPECT_EQ(fw.toString(), "1.1.4");
  std::vector<uint8_t> bytes;
  fw.serialise(bytes);
  EXPECT_EQ(bytes, (std::vector<uint8_t>{11, 4, 4, 1, 1, 0}));
}

TEST(PacketTest, RequestExtraFlagsSerialise) {
  RequestExtra r;
  r.flags = RequestExtra::kHardwareVersion | RequestExtra::kFirmwareVersion | RequestExtra::kUniqueId;
  std::vector<uint8_t> payload;
  r.serialise(payload);
  EXPECT_EQ(buildPacket(payload),
            (std::vector<uint8_t>{0xAA, 0x55, 0x04, 0x09, 0x02, 0x0B, 0x00, 0x04 ^ 0x09 ^ 0x02 ^ 0x0B}));
}

TEST(PacketTest, RawGyroCountMustMatchLength) {
  RawGyro g;
  g.frame_id = 9;
  g.samples = {{1, -2, 3}, {-4, 5, -6}};
  std::vector<uint8_t> bytes;
  g.serialise(bytes);
  ASSERT_EQ(bytes.size(), 2u + 2u + 12u);
  EXPECT_EQ(bytes[0], 13);
  EXPECT_EQ(bytes[1], 14);
  EXPECT_EQ(bytes[3], 6);  // count = 3N
  RawGyro back;
  ASSERT_TRUE(back.deserialise(bytes.data() + 2, bytes[1]));
  ASSERT_EQ(back.samples.size(), 2u);
  EXPECT_EQ(back.samples[1].z, -6);
  EXPECT_EQ(back.frame_id, 9);
  bytes[3] = 5;  // not a multiple of 3
  EXPECT_FALSE(back.deserialise(bytes.data() + 2, bytes[1]));
  bytes[3] = 3;  // one sample, but the length says two
  EXPECT_FALSE(back.deserialise(bytes.data() + 2, bytes[1]));
}

TEST(PacketTest, RawGyroChipAxesRotateIntoRobotAxes) {
  RawGyro::Sample s;
  s.x = 100;   // chip x = robot y
  s.y = -200;  // chip y = -robot x
  s.z = 300;
  const RawGyro::RobotRate r = RawGyro::toRobotAxes(s);
  const double unit = 0.00875 * M_PI / 180.0;
  EXPECT_NEAR(r.x, 200 * unit, 1e-12);
  EXPECT_NEAR(r.y, 100 * unit, 1e-12);
  EXPECT_NEAR(r.z, 300 * unit, 1e-12);
}

TEST(PacketTest, EveryFeedbackSubPayloadRoundTrips) {
  Feedback f;
  f.basic_sensors = BasicSensors();
  f.basic_sensors->timestamp = 65000;
  f.basic_sensors->left_encoder = 65535;
  f.basic_sensors->battery = 150;
  f.docking_ir = DockingIr{1, 2, 3};
  f.inertial = Inertial();
  f.inertial->angle = -17999;
  f.inertial->angle_rate = 321;
  f.cliff_adc = CliffAdc{100, 2000, 4095};
  f.motor_current = MotorCurrent{12, 34};
  f.hardware_version = HardwareVersion();
  f.hardware_version->major = 1;
  f.hardware_version->patch = 4;
  f.firmware_version = FirmwareVersion();
  f.firmware_version->major = 1;
  f.firmware_version->minor = 2;
  f.raw_gyro = RawGyro();
  f.raw_gyro->samples = {{10, 20, 30}, {40, 50, 60}, {-1, -2, -3}};
  f.general_purpose_input = GeneralPurposeInput();
  f.general_purpose_input->digital_input = 0x0F;
  f.general_purpose_input->analog = {1, 2, 3, 4095};
  f.unique_id = UniqueId();
  f.unique_id->words = {0xDEADBEEF, 0x01020304, 0xCAFEBABE};
  f.controller_info = ControllerInfo();
  f.controller_info->type = 1;
  f.controller_info->p = 100000;
  f.controller_info->i = 100;
  f.controller_info->d = 2000;

  std::vector<uint8_t> payload;
  f.serialise(payload);
  ASSERT_TRUE(isWellFormed(payload.data(), payload.size()));
  Feedback back;
  ASSERT_TRUE(parseFeedback(payload.data(), payload.size(), back));
  EXPECT_TRUE(back.unknown_ids.empty());
  EXPECT_TRUE(back.malformed_ids.empty());
  ASSERT_TRUE(back.basic_sensors && back.docking_ir && back.inertial && back.cliff_adc && back.motor_current &&
              back.hardware_version && back.firmware_version && back.raw_gyro && back.general_purpose_input &&
              back.unique_id && back.controller_info);
  EXPECT_EQ(back.basic_sensors->timestamp, 65000);
  EXPECT_EQ(back.basic_sensors->left_encoder, 65535);
  EXPECT_EQ(back.docking_ir->left, 3);
  EXPECT_EQ(back.inertial->angle, -17999);
  EXPECT_EQ(back.cliff_adc->left, 4095);
  EXPECT_EQ(back.motor_current->right, 34);
  EXPECT_EQ(back.hardware_version->toString(), "1.0.4");
  EXPECT_EQ(back.firmware_version->toString(), "1.2.0");
  EXPECT_EQ(back.raw_gyro->samples.size(), 3u);
  EXPECT_EQ(back.general_purpose_input->analog[3], 4095);
  EXPECT_EQ(back.unique_id->toString(), "DEADBEEF-01020304-CAFEBABE");
  EXPECT_EQ(back.controller_info->p, 100000u);
  // Re-serialising the parsed feedback gives the same bytes.
  std::vector<uint8_t> again;
  back.serialise(again);
  EXPECT_EQ(again, payload);
}

TEST(PacketTest, EveryCommandSubPayloadRoundTrips) {
  Commands c;
  c.base_control = BaseControl{-300, -1000};
  c.sound = Sound{1000, 50};
  c.sound_sequence = SoundSequence{6};
  c.request_extra = RequestExtra{0x0B};
  c.general_purpose_output = GeneralPurposeOutput{GeneralPurposeOutput::kLed1Green | GeneralPurposeOutput::kPower5v};
  c.set_controller_gains = SetControllerGains();
  c.set_controller_gains->type = 1;
  c.set_controller_gains->p = 123456;
  c.get_controller_gains = GetControllerGains{};
  std::vector<uint8_t> payload;
  c.serialise(payload);
  Commands back;
  ASSERT_TRUE(parseCommands(payload.data(), payload.size(), back));
  ASSERT_TRUE(back.base_control && back.sound && back.sound_sequence && back.request_extra &&
              back.general_purpose_output && back.set_controller_gains && back.get_controller_gains);
  EXPECT_EQ(back.base_control->speed, -300);
  EXPECT_EQ(back.base_control->radius, -1000);
  EXPECT_EQ(back.sound->note, 1000);
  EXPECT_EQ(back.sound->duration, 50);
  EXPECT_EQ(back.sound_sequence->sequence, 6);
  EXPECT_EQ(back.request_extra->flags, 0x0B);
  EXPECT_EQ(back.general_purpose_output->flags, 0x0220);
  EXPECT_EQ(back.set_controller_gains->p, 123456u);
  std::vector<uint8_t> again;
  back.serialise(again);
  EXPECT_EQ(again, payload);
}

TEST(PacketTest, UnknownIdsAreSkippedByTheirLength) {
  // unknown id 200 with 3 bytes (one of which looks like a known id), then a basic sensors block
  std::vector<uint8_t> payload{200, 3, 0x01, 0x0F, 0xAA};
  BasicSensors b;
  b.timestamp = 777;
  b.serialise(payload);
  payload.insert(payload.end(), {99, 0});  // an empty unknown sub-payload at the end
  Feedback f;
  ASSERT_TRUE(parseFeedback(payload.data(), payload.size(), f));
  ASSERT_TRUE(f.basic_sensors);
  EXPECT_EQ(f.basic_sensors->timestamp, 777);
  EXPECT_EQ(f.unknown_ids, (std::vector<uint8_t>{200, 99}));
}

TEST(PacketTest, KnownIdWithWrongLengthIsSkippedAndReported) {
  std::vector<uint8_t> payload{4, 2, 0x10, 0x00};  // inertial must be 7 bytes
  BasicSensors b;
  b.timestamp = 5;
  b.serialise(payload);
  Feedback f;
  ASSERT_TRUE(parseFeedback(payload.data(), payload.size(), f));
  EXPECT_FALSE(f.inertial);
  ASSERT_TRUE(f.basic_sensors);
  EXPECT_EQ(f.malformed_ids, (std::vector<uint8_t>{4}));
}

TEST(PacketTest, BrokenChainParsesNothing) {
  std::vector<uint8_t> payload;
  BasicSensors().serialise(payload);
  payload.push_back(4);  // a header without its length byte
  Feedback f;
  f.unknown_ids.push_back(1);  // must be cleared
  EXPECT_FALSE(isWellFormed(payload.data(), payload.size()));
  EXPECT_FALSE(parseFeedback(payload.data(), payload.size(), f));
  EXPECT_FALSE(f.basic_sensors);
  EXPECT_TRUE(f.unknown_ids.empty());
  payload.back() = 4;
  payload.push_back(7);  // claims 7 bytes, none follow
  EXPECT_FALSE(parseFeedback(payload.data(), payload.size(), f));
}
