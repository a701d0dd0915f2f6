// The bridge logic: firmware check, version requests, watchdog, hazards, motion commands.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/velocity_command.h"

using namespace kobuki_bridge;
using namespace kobuki_bridge::protocol;

namespace {
Feedback basic(uint16_t t, uint16_t left = 0, uint16_t right = 0) {
  Feedback f;
  f.basic_sensors = BasicSensors();
  f.basic_sensors->timestamp = t;
  f.basic_sensors->left_encoder = left;
  f.basic_sensors->right_encoder = right;
  f.inertial = Inertial();
  return f;
}

Feedback withFirmware(Feedback f, uint8_t major, uint8_t minor = 2, uint8_t patch = 0) {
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

Commands decode(const std::vector<uint8_t>& packet) {
  PacketFinder finder;
  finder.push(packet.data(), packet.size());
  std::vector<uint8_t> payload;
  Commands c;
  EXPECT_TRUE(finder.next(payload));
  EXPECT_TRUE(parseCommands(payload.data(), payload.size(), c));
  return c;
}

Twist2D twist(double v, double w) {
  Twist2D t;
  t.linear = v;
  t.angular = w;
  return t;
}

// A driver that has seen a supported firmware.
KobukiDriver ready(const DriverConfig& config = DriverConfig()) {
  KobukiDriver driver(config);
  driver.connected(0.0);
  driver.handleFeedback(withFirmware(basic(0), 1), 0.0);
  return driver;
}

// Firmware clock [ms] in step with host time now [s].
uint16_t firmwareMs(double now) {
  return static_cast<uint16_t>(static_cast<int64_t>(std::llround(now * 1000.0)) & 0xFFFF);
}

// A fresh (hazard-free, standing) feedback packet at now [s], then the command the driver answers with.
Commands commandAt(KobukiDriver& driver, double now) {
  driver.handleFeedback(basic(firmwareMs(now)), now);
  return decode(driver.commandPacket(now));
}

double fastestWheel(const Commands& c) {
  const WheelSpeeds w = baseControlToWheelSpeeds(*c.base_control);
  return std::max(std::fabs(w.left), std::fabs(w.right));
}
}  // namespace

TEST(KobukiDriverTest, AsksForVersionsUntilAnsweredThenStops) {
  KobukiDriver driver;
  driver.connected(0.0);
  Commands c = decode(driver.commandPacket(0.0));
  ASSERT_TRUE(c.request_extra);
  EXPECT_EQ(c.request_extra->flags,
            RequestExtra::kHardwareVersion | RequestExtra::kFirmwareVersion | RequestExtra::kUniqueId);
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

TEST(KobukiDriverTest, HoldsTheBaseUntilTheFirmwareIsKnown) {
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

TEST(KobukiDriverTest, RefusesFirmwareWhoseMajorIsNotOne) {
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

TEST(KobukiDriverTest, VelocityIsSentAndClamped) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.1, 0.0), 1.0);
  Commands c = commandAt(driver, 1.0);
  EXPECT_EQ(c.base_control->speed, 100);
  EXPECT_EQ(c.base_control->radius, 0);
  EXPECT_EQ(driver.lastCommandSource(), CommandSource::Velocity);
  driver.setVelocity(twist(5.0, 0.0), 1.1);
  EXPECT_EQ(commandAt(driver, 1.1).base_control->speed, 700);  // 0.7 m/s hardware limit
}

TEST(KobukiDriverTest, WatchdogStopsTheBaseAfterSilence) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 10.0);
  EXPECT_EQ(commandAt(driver, 10.5).base_control->speed, 200);
  EXPECT_FALSE(driver.watchdogTripped(10.5));
  EXPECT_EQ(commandAt(driver, 10.61).base_control->speed, 0);
  EXPECT_TRUE(driver.watchdogTripped(10.61));
  EXPECT_EQ(driver.watchdogTrips(), 1u);
  EXPECT_EQ(commandAt(driver, 11.0).base_control->speed, 0);
  EXPECT_EQ(driver.watchdogTrips(), 1u);  // counted once
  driver.setVelocity(twist(0.2, 0.0), 11.2);
  EXPECT_EQ(commandAt(driver, 11.2).base_control->speed, 200);
}

TEST(KobukiDriverTest, NonFiniteVelocityStops) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 0.0);
  std::string reason;
  EXPECT_FALSE(driver.setVelocity(twist(std::nan(""), 0.0), 0.1, &reason));
  EXPECT_EQ(decode(driver.commandPacket(0.1)).base_control->speed, 0);
}

TEST(KobukiDriverTest, BumperStopsForwardMotionUntilReleased) {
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

TEST(KobukiDriverTest, LiftedWheelStopsEverything) {
  KobukiDriver driver = ready();
  Feedback lifted = basic(20);
  lifted.basic_sensors->wheel_drop = BasicSensors::kWheelDropLeft;
  driver.handleFeedback(lifted, 0.02);
  driver.setVelocity(twist(-0.1, 0.0), 0.02);
  EXPECT_EQ(decode(driver.commandPacket(0.02)).base_control->speed, 0);
  std::string error;
  EXPECT_FALSE(driver.startStraight(-0.2, error));
}

TEST(KobukiDriverTest, MotionCommandDrivesAndReportsSuccess) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(0.01, error)) << error;  // 1 cm = 117 ticks
  EXPECT_TRUE(driver.motionRunning());
  std::string reason;
  EXPECT_FALSE(driver.setVelocity(twist(0.3, 0.0), 0.0, &reason));  // cmd_vel ignored meanwhile
  EXPECT_FALSE(driver.startStraight(1.0, error));                   // one at a time
  std::optional<MotionOutcome> done;
  uint16_t t = 0, ticks = 0;
  for (int i = 0; i < 100 && !done; ++i) {
    t = static_cast<uint16_t>(t + 20);
    ticks = static_cast<uint16_t>(ticks + 4);  // what a base at ~0.02 m/s would count
    done = driver.handleFeedback(basic(t, ticks, ticks), t / 1000.0);
    if (!done) {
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

TEST(KobukiDriverTest, BumperAbortsARunningMotion) {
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

TEST(KobukiDriverTest, LinkLossAbortsARunningMotion) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(1.0, error));
  const auto done = driver.disconnected("hang-up");
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("link lost"), std::string::npos);
  EXPECT_FALSE(driver.cancelMotion("again"));  // nothing left to cancel
}

TEST(KobukiDriverTest, ReconnectKeepsOdometryContinuous) {
  KobukiDriver driver = ready();
  driver.handleFeedback(basic(20, 100, 100), 0.02);  // 0.43 m/s
  const double x = driver.odometry().pose().x;
  EXPECT_GT(x, 0.0);
  driver.connected(1.0);
  driver.handleFeedback(withFirmware(basic(5, 0, 0), 1), 1.0);  // counters restarted
  driver.handleFeedback(basic(25, 10, 10), 1.02);
  EXPECT_NEAR(driver.odometry().pose().x, x + 10.0 * driver.odometry().metresPerTick(), 1e-12);
}

TEST(KobukiDriverTest, EncoderAndGyroOdometryRunSideBySide) {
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

// Issue 12: a command at t = 1000 s followed by a clock at 900 s (a step back, a restarted simulation,
// a looping bag) used to keep sending 300 mm/s: 900 - 1000 is never more than the timeout.
TEST(KobukiDriverTest, WatchdogFiresWhenTheClockGoesBackwards) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.3, 0.0), 1000.0);
  EXPECT_EQ(commandAt(driver, 1000.0).base_control->speed, 300);
  EXPECT_EQ(commandAt(driver, 900.0).base_control->speed, 0);
  EXPECT_TRUE(driver.watchdogTripped(900.0));
  EXPECT_EQ(commandAt(driver, 900.1).base_control->speed, 0);
  // a new command on the new clock drives again
  driver.setVelocity(twist(0.3, 0.0), 900.2);
  EXPECT_EQ(commandAt(driver, 900.2).base_control->speed, 300);
}

TEST(KobukiDriverTest, SensorTimestampsFromTheFutureAreNotFresh) {
  KobukiDriver driver = ready();
  driver.handleFeedback(basic(100), 5.0);
  EXPECT_FALSE(driver.sensorsStale(5.1));
  EXPECT_TRUE(driver.sensorsStale(4.0));  // clock went back: not fresh
  EXPECT_TRUE(driver.sensorsStale(5.21));
}

// Issue 12: valid packets without the basic-sensors sub-payload kept a 400 mm/s motion running forever
// with stale hazard flags.
TEST(KobukiDriverTest, MotionAbortsWhenBasicSensorsStopComing) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(2.0, error)) << error;
  std::optional<MotionOutcome> done;
  double now = 0.0;
  Feedback inertial_only;
  inertial_only.inertial = Inertial();
  while (!done && now < 1.0) {
    now += 0.02;
    done = driver.handleFeedback(inertial_only, now);
  }
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("stale"), std::string::npos) << done->message;
  EXPECT_GT(now, 0.2 - 1e-9);
  EXPECT_LT(now, 0.25);
  // cmd_vel too is held while the data is stale
  driver.setVelocity(twist(0.2, 0.0), now);
  EXPECT_EQ(decode(driver.commandPacket(now)).base_control->speed, 0);
  EXPECT_EQ(driver.blockReason(), "sensor data stale");
}

TEST(KobukiDriverTest, MotionAbortsOnAFrozenFirmwareClock) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startRotate(M_PI, RotationDirection::Clockwise, error)) << error;
  std::optional<MotionOutcome> done;
  double now = 0.0;
  while (!done && now < 1.0) {
    now += 0.02;
    done = driver.handleFeedback(basic(0), now);  // the same firmware timestamp every time
  }
  ASSERT_TRUE(done);
  EXPECT_NE(done->message.find("stale"), std::string::npos) << done->message;
  EXPECT_LT(now, 0.25);
}

TEST(KobukiDriverTest, MotionAbortsWhenNoPacketArrivesAtAll) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(1.0, error)) << error;
  EXPECT_FALSE(driver.checkTimeouts(0.1));
  const auto done = driver.checkTimeouts(0.21);
  ASSERT_TRUE(done);
  EXPECT_FALSE(driver.motionRunning());
  EXPECT_EQ(decode(driver.commandPacket(0.21)).base_control->speed, 0);
}

TEST(KobukiDriverTest, MotionIsRefusedWithoutSensorDataOnThisLink) {
  KobukiDriver driver = ready();
  driver.connected(1.0);
  driver.handleFeedback(withFirmware(Feedback(), 1), 1.0);  // versions, but no basic sensors yet
  std::string error;
  EXPECT_FALSE(driver.startStraight(0.5, error));
  EXPECT_NE(error.find("sensor"), std::string::npos) << error;
}

TEST(KobukiDriverTest, MotionAbortsWhenItTravelsFarBeyondTheGoal) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(0.1, error)) << error;
  // The encoders report 7 cm per 0.1 s whatever is commanded (a runaway base): past the goal without
  // ever being within its tolerance, then beyond goal + max_overshoot_distance (0.1 m).
  const auto ticks = static_cast<uint16_t>(0.07 / driver.odometry().metresPerTick());
  std::optional<MotionOutcome> done;
  double now = 0.0;
  uint16_t left = 0;
  for (int i = 0; i < 10 && !done; ++i) {
    now += 0.1;
    left = static_cast<uint16_t>(left + ticks);
    done = driver.handleFeedback(basic(firmwareMs(now), left, left), now);
  }
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("travelled"), std::string::npos) << done->message;
}

TEST(KobukiDriverTest, GoalsBeyondTheConfiguredDistanceOrAngleAreRefused) {
  DriverConfig config;
  config.motion.max_distance = 2.0;
  config.motion.max_angle = M_PI;
  KobukiDriver driver = ready(config);
  std::string error;
  EXPECT_FALSE(driver.startStraight(-2.5, error));
  EXPECT_NE(error.find("max_distance"), std::string::npos) << error;
  EXPECT_FALSE(driver.startRotate(3.5, RotationDirection::CounterClockwise, error));
  EXPECT_NE(error.find("max_angle"), std::string::npos) << error;
  EXPECT_TRUE(driver.startStraight(2.0, error)) << error;
}

// Issue 12: cmd_vel/max_linear_speed: -0.5 turned every command, zero included, into +500 mm/s.
TEST(KobukiDriverTest, InvalidLimitsAreRefusedAndTheBaseIsHeldStill) {
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {-0.5, 0.0, nan, inf, 0.8}) {
    DriverConfig config;
    config.max_linear_speed = bad;
    const std::string problems = validate(config);
    EXPECT_NE(problems.find("cmd_vel/max_linear_speed"), std::string::npos) << bad << ": " << problems;
    KobukiDriver driver = ready(config);
    EXPECT_EQ(driver.configError(), problems);
    std::string reason;
    EXPECT_FALSE(driver.setVelocity(twist(0.0, 0.0), 0.0, &reason));
    EXPECT_NE(reason.find("cmd_vel/max_linear_speed"), std::string::npos);
    EXPECT_EQ(commandAt(driver, 0.01).base_control->speed, 0) << bad;
    std::string error;
    EXPECT_FALSE(driver.startStraight(0.5, error));
    EXPECT_FALSE(std::isnan(driver.odometry().pose().x));
  }
  struct Case {
    const char* name;
    void (*set)(DriverConfig&, double);
  };
  const Case cases[] = {
      {"cmd_vel/max_angular_speed", [](DriverConfig& c, double v) { c.max_angular_speed = v; }},
      {"cmd_vel/timeout", [](DriverConfig& c, double v) { c.cmd_vel_timeout = v; }},
      {"sensor_timeout", [](DriverConfig& c, double v) { c.sensor_timeout = v; }},
      {"motion/max_linear_speed", [](DriverConfig& c, double v) { c.motion.max_linear_speed = v; }},
      {"motion/max_angular_speed", [](DriverConfig& c, double v) { c.motion.max_angular_speed = v; }},
      {"motion/linear_acceleration", [](DriverConfig& c, double v) { c.motion.linear_acceleration = v; }},
      {"motion/max_distance", [](DriverConfig& c, double v) { c.motion.max_distance = v; }},
      {"motion/max_angle", [](DriverConfig& c, double v) { c.motion.max_angle = v; }},
      {"motion/max_overshoot_distance", [](DriverConfig& c, double v) { c.motion.max_overshoot_distance = v; }},
      {"motion/timeout_factor", [](DriverConfig& c, double v) { c.motion.timeout_factor = v; }},
      {"robot/wheel_base", [](DriverConfig& c, double v) { c.odometry.wheel_base = v; }},
      {"robot/wheel_radius", [](DriverConfig& c, double v) { c.odometry.wheel_radius = v; }},
  };
  for (const Case& c : cases) {
    for (double bad : {-1.0, 0.0, nan, inf}) {
      DriverConfig config;
      c.set(config, bad);
      EXPECT_NE(validate(config).find(c.name), std::string::npos) << c.name << " = " << bad << ": " << validate(config);
    }
  }
  // NaN slipped through comparisons like "< 0" before
  DriverConfig config;
  config.motion.heading_gain = nan;
  config.motion.min_linear_speed = nan;
  const std::string problems = validate(config);
  EXPECT_NE(problems.find("motion/heading_gain"), std::string::npos) << problems;
  EXPECT_NE(problems.find("motion/min_linear_speed"), std::string::npos) << problems;
  EXPECT_TRUE(validate(DriverConfig()).empty()) << validate(DriverConfig());
}

TEST(KobukiDriverTest, CmdVelNeverDrivesAWheelBeyondTheLimit) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.7, 1.9), 0.0);  // 0.7 + 1.9 * 0.115 = 0.92 m/s on the outer wheel
  const Commands c = commandAt(driver, 0.01);
  EXPECT_LE(fastestWheel(c), 0.7 + 1e-9);
  EXPECT_GT(fastestWheel(c), 0.69);
  EXPECT_GT(c.base_control->radius, 0);  // still turning left, on the same curve
  EXPECT_NEAR(c.base_control->radius, 1000.0 * 0.7 / 1.9, 1.0);
}

TEST(KobukiDriverTest, StopPacketIsTheDocumentedStop) {
  const std::vector<uint8_t> expected = {0xAA, 0x55, 0x06, 0x01, 0x04, 0x00, 0x00, 0x00, 0x00, 0x03};
  EXPECT_EQ(KobukiDriver::stopPacket(), expected);
}

// Found by kobuki_driver_fuzzer: after disconnected() (and before connected()) the driver still counted
// the old link's sensor data as fresh, so a command packet asked for then could drive on it.
TEST(KobukiDriverTest, NothingDrivesOnTheDataOfALostLink) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 0.05);
  EXPECT_EQ(commandAt(driver, 0.05).base_control->speed, 200);
  driver.disconnected("hang-up");
  EXPECT_TRUE(driver.sensorsStale(0.06));
  EXPECT_EQ(decode(driver.commandPacket(0.06)).base_control->speed, 0);
}

// Found by kobuki_driver_fuzzer: a hazard aborted a motion only when it changed the command of that very
// step. With motion/min_linear_speed 0, the first step after the start asks for no forward speed (the
// ramp starts at zero), so a lifted wheel reported then left the goal running (held still, to resume
// when the wheel came down).
TEST(KobukiDriverTest, ALiftedWheelAbortsAMotionWhateverItAsksForAtThatMoment) {
  DriverConfig config;
  config.motion.min_linear_speed = 0.0;
  KobukiDriver driver = ready(config);
  std::string error;
  ASSERT_TRUE(driver.startStraight(1.0, error)) << error;
  Feedback lifted = basic(0);  // same firmware time as the start: no time elapsed, the ramp is at zero
  lifted.basic_sensors->wheel_drop = BasicSensors::kWheelDropRight;
  const auto done = driver.handleFeedback(lifted, 0.01);
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->succeeded);
  EXPECT_NE(done->message.find("wheel lifted"), std::string::npos) << done->message;
  EXPECT_FALSE(driver.motionRunning());
}

TEST(KobukiDriverTest, ABumperLetsABackwardsMotionBackAway) {
  KobukiDriver driver = ready();
  std::string error;
  ASSERT_TRUE(driver.startStraight(-0.3, error)) << error;
  Feedback bumped = basic(20);
  bumped.basic_sensors->bumper = BasicSensors::kBumperCentre;
  EXPECT_FALSE(driver.handleFeedback(bumped, 0.02));
  EXPECT_TRUE(driver.motionRunning());
  const Commands c = decode(driver.commandPacket(0.02));
  EXPECT_LT(c.base_control->speed, 0);
  EXPECT_EQ(c.base_control->radius, 0);  // no turning into it
}

// Found by kobuki_driver_fuzzer: freshness was judged against the last packet whose firmware clock moved
// only. Fresh data at 5.0 s, a frozen-clock packet at 10.0 s, then the host clock back at 5.1 s: the data
// counted as 0.1 s old and the base drove. A clock behind any packet's arrival went backwards: stale.
TEST(KobukiDriverTest, AClockBehindTheLastPacketIsNeverFresh) {
  KobukiDriver driver = ready();
  driver.setVelocity(twist(0.2, 0.0), 5.0);
  driver.handleFeedback(basic(100), 5.0);
  EXPECT_EQ(decode(driver.commandPacket(5.0)).base_control->speed, 200);
  driver.handleFeedback(basic(100), 10.0);  // frozen firmware clock
  EXPECT_TRUE(driver.sensorsStale(5.1));
  driver.setVelocity(twist(0.2, 0.0), 5.1);
  EXPECT_EQ(decode(driver.commandPacket(5.1)).base_control->speed, 0);
}
