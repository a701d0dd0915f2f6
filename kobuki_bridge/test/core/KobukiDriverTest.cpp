// The bridge logic: firmware check, version requests, watchdog, hazards, motion commands.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::protocol;

namespace
{
Feedback basic(uint16_t t, uint16_t left = 0, uint16_t right = 0)
{
  Feedback f;
  f.basic_sensors = BasicSensors();
  f.basic_sensors->timestamp = t;
  f.basic_sensors->left_encoder = left;
  f.basic_sensors->right_encoder = right;
  f.inertial = Inertial();
  return f;
}

Feedback withFirmware(Feedback f, uint8_t major, uint8_t minor = 2, uint8_t patch = 0)
{
  FirmwareVersion fw;
  fw.major = major;
  fw.minor = minor;
  fw.patch = patch;
  f.firmware_version = fw;
  HardwareVersion hw;
  hw.major = 1;
  f.hardware_version = hw;
  f.unique_id = UniqueId();
  return f;
}

Commands decode(const std::vector<uint8_t>& packet)
{
  PacketFinder finder;
  finder.push(packet.data(), packet.size());
  std::vector<uint8_t> payload;
  Commands c;
  EXPECT_TRUE(finder.next(payload));
  EXPECT_TRUE(parseCommands(payload.data(), payload.size(), c));
  return c;
}

Twist2D twist(double v, double w)
{
  Twist2D t;
  t.linear = v;
  t.angular = w;
  return t;
}

// A driver that has seen a supported firmware.
KobukiDriver ready()
{
  KobukiDriver driver;
  driver.connected(0.0);
  driver.handleFeedback(withFirmware(basic(0), 1), 0.0);
  return driver;
}
}  // namespace

TEST(KobukiDriverTest, AsksForVersionsUntilAnsweredThenStops)
{
  KobukiDriver driver;
  driver.connected(0.0);
  Commands c = decode(driver.commandPacket(0.0));
  ASSERT_TRUE(c.request_extra);
  EXPECT_EQ(c.request_extra->flags, RequestExtra::kHardwareVersion | RequestExtra::kFirmwareVersion | RequestExtra::kUniqueId);
  ASSERT_TRUE(c.base_control);
  EXPECT_EQ(c.base_control->speed, 0);
  EXPECT_FALSE(decode(driver.commandPacket(0.1)).request_extra);  // not before the period
  EXPECT_TRUE(decode(driver.commandPacket(0.6)).request_extra);
  driver.handleFeedback(withFirmware(basic(0), 1, 1, 4), 0.7);
  EXPECT_EQ(driver.firmwareState(), FirmwareState::Accepted);
  EXPECT_EQ(driver.firmwareVersion()->toString(), "1.1.4");
  EXPECT_FALSE(decode(driver.commandPacket(2.0)).request_extra);
  // after a reconnect the firmware is checked again
  driver.connected(3.0);
  EXPECT_EQ(driver.firmwareState(), FirmwareState::Unknown);
  EXPECT_TRUE(decode(driver.commandPacket(3.0)).request_extra);
}

TEST(KobukiDriverTest, HoldsTheBaseUntilTheFirmwareIsKnown)
{
  KobukiDriver driver;
  driver.connected(0.0);
  driver.handleFeedback(basic(0), 0.0);
  driver.setVelocity(twist(0.2, 0.0), 0.0);
  EXPECT_EQ(decode(driver.commandPacket(0.0)).base_control->speed, 0);
  EXPECT_EQ(driver.lastCommandSource(), CommandSource::Blocked);
  std::string error;
  EXPECT_FALSE(driver.startStraight(1.0, error));
  EXPECT_NE(error.find("firmware"), std::string::npos);
}

TEST(KobukiDriverTest, RefusesFirmwareWhoseMajorIsNotOne)
{
  KobukiDriver driver;
  driver.connected(0.0);
  driver.handleFeedback(withFirmware(basic(0), 2, 0, 0), 0.0);
  EXPECT_EQ(driver.firmwareState(), FirmwareState::Refused);
  driver.setVelocity(twist(0.2, 0.0), 0.0);
  EXPECT_EQ(decode(driver.commandPacket(0.0)).base_control->speed, 0);
  std::string error;
  EXPECT_FALSE(driver.startRotate(1.0, RotationDirection::Clockwise, error));
  EXPECT_NE(error.find("2.0.0"), std::string::npos);
  // odometry is not trusted either
  driver.handleFeedback(basic(20, 500, 500), 0.02);
  EXPECT_EQ(driver.odometry().pose().x, 0.0);
}

TEST(KobukiDriverTest, VelocityIsSentAndClamped)
{
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.1, 0.0), 1.0);
  Commands c = decode(driver.commandPacket(1.0));
  EXPECT_EQ(c.base_control->speed, 100);
  EXPECT_EQ(c.base_control->radius, 0);
  EXPECT_EQ(driver.lastCommandSource(), CommandSource::Velocity);
  driver.setVelocity(twist(5.0, 0.0), 1.1);
  EXPECT_EQ(decode(driver.commandPacket(1.1)).base_control->speed, 700);  // 0.7 m/s hardware limit
}

TEST(KobukiDriverTest, WatchdogStopsTheBaseAfterSilence)
{
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 10.0);
  EXPECT_EQ(decode(driver.commandPacket(10.5)).base_control->speed, 200);
  EXPECT_FALSE(driver.watchdogTripped(10.5));
  EXPECT_EQ(decode(driver.commandPacket(10.61)).base_control->speed, 0);
  EXPECT_TRUE(driver.watchdogTripped(10.61));
  EXPECT_EQ(driver.watchdogTrips(), 1u);
  EXPECT_EQ(decode(driver.commandPacket(11.0)).base_control->speed, 0);
  EXPECT_EQ(driver.watchdogTrips(), 1u);  // counted once
  driver.setVelocity(twist(0.2, 0.0), 11.2);
  EXPECT_EQ(decode(driver.commandPacket(11.2)).base_control->speed, 200);
}

TEST(KobukiDriverTest, NonFiniteVelocityStops)
{
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 0.0);
  std::string reason;
  EXPECT_FALSE(driver.setVelocity(twist(std::nan(""), 0.0), 0.1, &reason));
  EXPECT_EQ(decode(driver.commandPacket(0.1)).base_control->speed, 0);
}

TEST(KobukiDriverTest, BumperStopsForwardMotionUntilReleased)
{
  KobukiDriver driver = ready();
  Feedback bumped = basic(20);
  bumped.basic_sensors->bumper = BasicSensors::kBumperCentre;
  driver.handleFeedback(bumped, 0.02);
  driver.setVelocity(twist(0.2, 0.3), 0.02);
  EXPECT_EQ(decode(driver.commandPacket(0.02)).base_control->speed, 0);
  EXPECT_EQ(driver.lastCommandSource(), CommandSource::Blocked);
  EXPECT_EQ(driver.blockReason(), "bumper pressed");
  driver.setVelocity(twist(-0.1, 0.0), 0.03);  // backing away is allowed
  EXPECT_EQ(decode(driver.commandPacket(0.03)).base_control->speed, -100);
  std::string error;
  EXPECT_FALSE(driver.startStraight(0.5, error));
  EXPECT_NE(error.find("bumper"), std::string::npos);
  driver.handleFeedback(basic(40), 0.04);  // released
  driver.setVelocity(twist(0.2, 0.0), 0.04);
  EXPECT_EQ(decode(driver.commandPacket(0.04)).base_control->speed, 200);
}

TEST(KobukiDriverTest, LiftedWheelStopsEverything)
{
  KobukiDriver driver = ready();
  Feedback lifted = basic(20);
  lifted.basic_sensors->wheel_drop = BasicSensors::kWheelDropLeft;
  driver.handleFeedback(lifted, 0.02);
  driver.setVelocity(twist(-0.1, 0.0), 0.02);
  EXPECT_EQ(decode(driver.commandPacket(0.02)).base_control->speed, 0);
  std::string error;
  EXPECT_FALSE(driver.startStraight(-0.2, error));
}

TEST(KobukiDriverTest, MotionCommandDrivesAndReportsSuccess)
{
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(0.01, error)) << error;  // 1 cm = 117 ticks
  EXPECT_TRUE(driver.motionRunning());
  std::string reason;
  EXPECT_FALSE(driver.setVelocity(twist(0.3, 0.0), 0.0, &reason));  // cmd_vel ignored meanwhile
  EXPECT_FALSE(driver.startStraight(1.0, error));                  // one at a time
  std::optional<MotionOutcome> done;
  uint16_t t = 0, ticks = 0;
  for (int i = 0; i < 100 && !done; ++i)
  {
    t = static_cast<uint16_t>(t + 20);
    ticks = static_cast<uint16_t>(ticks + 4);  // what a base at ~0.02 m/s would count
    done = driver.handleFeedback(basic(t, ticks, ticks), t / 1000.0);
    if (!done)
    {
      const Commands c = decode(driver.commandPacket(t / 1000.0));
      EXPECT_GT(c.base_control->speed, 0);
      EXPECT_EQ(driver.lastCommandSource(), CommandSource::Motion);
    }
  }
  ASSERT_TRUE(done);
  EXPECT_TRUE(done->succeeded) << done->message;
  EXPECT_NEAR(done->progress, 0.01, 0.003);
  EXPECT_EQ(decode(driver.commandPacket(10.0)).base_control->speed, 0);
}

TEST(KobukiDriverTest, BumperAbortsARunningMotion)
{
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startRotate(M_PI, RotationDirection::CounterClockwise, error));
  Feedback bumped = basic(20);
  bumped.basic_sensors->bumper = BasicSensors::kBumperLeft;
  const auto done = driver.handleFeedback(bumped, 0.02);
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("bumper"), std::string::npos);
  EXPECT_FALSE(driver.motionRunning());
  EXPECT_EQ(decode(driver.commandPacket(0.02)).base_control->speed, 0);
}

TEST(KobukiDriverTest, LinkLossAbortsARunningMotion)
{
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(1.0, error));
  const auto done = driver.disconnected("hang-up");
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("link lost"), std::string::npos);
  EXPECT_FALSE(driver.cancelMotion("again"));  // nothing left to cancel
}

TEST(KobukiDriverTest, ReconnectKeepsOdometryContinuous)
{
  KobukiDriver driver = ready();
  driver.handleFeedback(basic(20, 100, 100), 0.02);  // 0.43 m/s
  const double x = driver.odometry().pose().x;
  EXPECT_GT(x, 0.0);
  driver.connected(1.0);
  driver.handleFeedback(withFirmware(basic(5, 0, 0), 1), 1.0);  // counters restarted
  driver.handleFeedback(basic(25, 10, 10), 1.02);
  EXPECT_NEAR(driver.odometry().pose().x, x + 10.0 * driver.odometry().metresPerTick(), 1e-12);
}

TEST(KobukiDriverTest, EncoderAndGyroOdometryRunSideBySide)
{
  DriverConfig config;
  config.odometry.heading_source = HeadingSource::Encoder;
  KobukiDriver driver(config);
  driver.connected(0.0);
  Feedback f = withFirmware(basic(0), 1);
  driver.handleFeedback(f, 0.0);
  f = basic(100, 0, 0);
  f.inertial->angle = 1000;  // the gyro turned 10 deg, the wheels did not
  driver.handleFeedback(f, 0.1);
  EXPECT_EQ(driver.odometry().pose().theta, 0.0);  // configured: encoder heading
  EXPECT_NEAR(driver.gyroOdometry().pose().theta, 10.0 * M_PI / 180.0, 1e-9);
  ASSERT_TRUE(driver.gyroHeading());
  EXPECT_NEAR(*driver.gyroHeading(), 10.0 * M_PI / 180.0, 1e-9);
}
