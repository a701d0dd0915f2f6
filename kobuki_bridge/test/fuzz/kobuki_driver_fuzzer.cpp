// libFuzzer target: the ROS-free KobukiDriver and MotionController fed random feedback (structured and
// raw bytes through the packet finder), cmd_vel, motion goals, reconnects and clock steps (forwards,
// backwards, huge), with the safety invariants asserted after every command packet:
//   - no wheel of a command exceeds the limit of its source (cmd_vel/max_linear_speed or
//     motion/max_linear_speed), nor the base's 0.7 m/s;
//   - a lifted wheel gives a stop; a bumper or a cliff never lets the base go forward or turn
//     (straight reverse, backing away, is the one motion allowed, by cmd_vel or a backwards goal);
//     a lifted wheel aborts any motion command, a bumper or a cliff every one but a backwards straight;
//   - the watchdog always fires: without an accepted cmd_vel within cmd_vel/timeout (or with the clock
//     behind the last one) and no motion running, the command is a stop;
//   - without any basic-sensors sub-payload within sensor_timeout the command is a stop and no
//     motion command survives checkTimeouts();
//   - with a refused configuration every command is a stop;
//   - odometry never becomes NaN or infinite.
// The models behind these checks are kept here, independent of the driver's own bookkeeping.
// A violation calls __builtin_trap(), so libFuzzer reports it as a crash.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/velocity_command.h"

using namespace kobuki_bridge;

namespace {
void check(bool condition, const char* what) {
  if (!condition) {
    std::fprintf(stderr, "kobuki_driver_fuzzer: invariant violated: %s\n", what);
    __builtin_trap();
  }
}

// Doubles that matter: ordinary values in a range, plus NaN, infinities, huge and tiny ones.
double interesting(FuzzedDataProvider& in, double low, double high) {
  switch (in.ConsumeIntegralInRange<int>(0, 9)) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return in.ConsumeBool() ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
    case 2:
      return in.ConsumeBool() ? 1e300 : -1e300;
    case 3:
      return in.ConsumeBool() ? 0.0 : -0.0;
    default:
      return in.ConsumeFloatingPointInRange<double>(low, high);
  }
}

DriverConfig fuzzedConfig(FuzzedDataProvider& in) {
  DriverConfig c;
  if (in.ConsumeBool()) return c;  // the shipped defaults, half of the time
  // Mostly valid values, sometimes anything (then the driver must refuse to drive).
  const bool anything = in.ConsumeIntegralInRange<int>(0, 7) == 0;
  auto value = [&](double low, double high) {
    return anything ? interesting(in, -1.0, 10.0) : in.ConsumeFloatingPointInRange<double>(low, high);
  };
  c.max_linear_speed = value(0.01, 0.7);
  c.max_angular_speed = value(0.1, 3.0);
  c.cmd_vel_timeout = value(0.05, 2.0);
  c.sensor_timeout = std::min(c.cmd_vel_timeout, value(0.02, 0.5));
  c.motion.max_linear_speed = value(0.05, 0.7);
  c.motion.max_angular_speed = value(0.1, 3.0);
  c.motion.max_heading_correction = value(0.0, 0.5);
  c.motion.heading_gain = value(0.0, 10.0);
  c.motion.linear_acceleration = value(0.1, 5.0);
  c.motion.min_linear_speed = std::min(c.motion.max_linear_speed, value(0.0, 0.05));
  c.odometry.wheel_base = value(0.1, 0.5);
  c.odometry.heading_source = in.ConsumeBool() ? HeadingSource::Gyro : HeadingSource::Encoder;
  return c;
}

protocol::Feedback fuzzedFeedback(FuzzedDataProvider& in, uint16_t& firmware_ms) {
  protocol::Feedback f;
  if (in.ConsumeIntegralInRange<int>(0, 7) != 0) {
    protocol::BasicSensors s;
    // Usually the firmware clock moves 20 ms; sometimes it freezes or jumps.
    const int clock = in.ConsumeIntegralInRange<int>(0, 9);
    firmware_ms = static_cast<uint16_t>(firmware_ms + (clock == 0   ? 0
                                                       : clock == 1 ? in.ConsumeIntegral<uint16_t>()
                                                                    : 20));
    s.timestamp = firmware_ms;
    // Hazards are rare, so the motion paths get exercised too.
    if (in.ConsumeIntegralInRange<int>(0, 5) == 0) {
      s.bumper = in.ConsumeIntegral<uint8_t>();
      s.cliff = in.ConsumeIntegral<uint8_t>();
      s.wheel_drop = in.ConsumeIntegral<uint8_t>();
    }
    s.left_encoder = in.ConsumeIntegral<uint16_t>();
    s.right_encoder = in.ConsumeIntegral<uint16_t>();
    s.battery = in.ConsumeIntegral<uint8_t>();
    f.basic_sensors = s;
  }
  if (in.ConsumeBool()) {
    protocol::Inertial i;
    i.angle = in.ConsumeIntegral<int16_t>();
    i.angle_rate = in.ConsumeIntegral<int16_t>();
    f.inertial = i;
  }
  if (in.ConsumeIntegralInRange<int>(0, 3) == 0) {
    protocol::FirmwareVersion fw;
    fw.major = in.ConsumeIntegralInRange<int>(0, 7) == 0 ? in.ConsumeIntegral<uint8_t>() : 1;
    fw.minor = in.ConsumeIntegral<uint8_t>();
    f.firmware_version = fw;
    f.hardware_version = protocol::HardwareVersion();
    f.unique_id = protocol::UniqueId();
  }
  return f;
}

struct Harness {
  DriverConfig config;
  KobukiDriver driver;
  bool config_valid;
  double now = 0.0;
  uint16_t firmware_ms = 0;
  std::optional<double> last_accepted_velocity;  ///< model of the watchdog [s]
  std::optional<double> last_basic_sensors;      ///< model of sensor staleness [s]
  protocol::PacketFinder finder;

  explicit Harness(const DriverConfig& c) : config(c), driver(c), config_valid(validate(c).empty()) {}

  void feed(const protocol::Feedback& f) {
    if (f.basic_sensors) last_basic_sensors = now;
    driver.handleFeedback(f, now);
    checkOdometry();
    if (config_valid && driver.hazards().wheel_drop)
      check(!driver.motionRunning(), "a motion command survives a lifted wheel");
    if (config_valid && driver.hazards().any() && driver.motionRunning())
      check(driver.motionType() == MotionType::Straight && driver.motionTarget() < 0.0,
            "a motion command other than backing straight away survives a bumper or cliff");
  }

  void checkOdometry() {
    const Pose2D& p = driver.odometry().pose();
    check(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta), "odometry pose is finite");
    const Twist2D& t = driver.odometry().twist();
    check(std::isfinite(t.linear) && std::isfinite(t.angular), "odometry twist is finite");
  }

  void checkTimeouts() {
    driver.checkTimeouts(now);
    const bool no_sensors =
        !last_basic_sensors || now < *last_basic_sensors || now - *last_basic_sensors > config.sensor_timeout;
    if (config_valid && no_sensors) check(!driver.motionRunning(), "a motion command outlives stale sensor data");
  }

  void commandAndCheck() {
    const std::vector<uint8_t> packet = driver.commandPacket(now);
    protocol::PacketFinder decoder;
    decoder.push(packet.data(), packet.size());
    std::vector<uint8_t> payload;
    check(decoder.next(payload), "the command packet frames");
    protocol::Commands commands;
    check(protocol::parseCommands(payload.data(), payload.size(), commands), "the command packet parses");
    check(commands.base_control.has_value(), "every command packet has a base control");
    const protocol::BaseControl& bc = *commands.base_control;
    const bool stop = bc.speed == 0;

    if (!config_valid) {
      check(stop, "a refused configuration drives");
      return;
    }
    const WheelSpeeds wheels = baseControlToWheelSpeeds(bc, config.odometry.wheel_base);
    const double fastest = std::max(std::fabs(wheels.left), std::fabs(wheels.right));
    const CommandSource source = driver.lastCommandSource();
    const double limit = source == CommandSource::Motion ? config.motion.max_linear_speed : config.max_linear_speed;
    check(fastest <= limit + 1e-9, "a wheel exceeds the limit of its source");
    check(fastest <= kMaxLinearSpeed + 1e-9, "a wheel exceeds the base's limit");

    const Hazards& h = driver.hazards();
    if (h.wheel_drop) check(stop, "a lifted wheel does not stop the base");
    if (h.bumper || h.cliff) {
      check(bc.speed <= 0, "a bumper or cliff lets the base drive forward");
      check(stop || bc.radius == 0, "a bumper or cliff lets the base turn");
    }

    const bool watchdog_due = !last_accepted_velocity || now < *last_accepted_velocity ||
                              now - *last_accepted_velocity > config.cmd_vel_timeout;
    if (!driver.motionRunning() && watchdog_due) check(stop, "the watchdog did not fire");
    const bool no_sensors =
        !last_basic_sensors || now < *last_basic_sensors || now - *last_basic_sensors > config.sensor_timeout;
    if (no_sensors) check(stop, "the base drives on stale sensor data");
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  Harness h(fuzzedConfig(in));
  h.now = in.ConsumeFloatingPointInRange<double>(0.0, 1e6);
  h.driver.connected(h.now);

  for (int step = 0; step < 400 && in.remaining_bytes() > 0; ++step) {
    switch (in.ConsumeIntegralInRange<int>(0, 10)) {
      case 0:
      case 1:
      case 2:
        h.feed(fuzzedFeedback(in, h.firmware_ms));
        break;
      case 3: {
        // Raw bytes through the packet finder and parser, as the nodelet does.
        const std::vector<uint8_t> bytes = in.ConsumeBytes<uint8_t>(in.ConsumeIntegralInRange<size_t>(0, 64));
        h.finder.push(bytes.data(), bytes.size());
        std::vector<uint8_t> payload;
        while (h.finder.next(payload)) {
          protocol::Feedback f;
          if (protocol::parseFeedback(payload.data(), payload.size(), f)) h.feed(f);
        }
        break;
      }
      case 4: {
        Twist2D v;
        v.linear = interesting(in, -2.0, 2.0);
        v.angular = interesting(in, -8.0, 8.0);
        if (h.driver.setVelocity(v, h.now)) h.last_accepted_velocity = h.now;
        break;
      }
      case 5: {
        std::string error;
        if (in.ConsumeBool())
          h.driver.startStraight(interesting(in, -3.0, 3.0), error);
        else
          h.driver.startRotate(interesting(in, 0.0, 7.0),
                               in.ConsumeBool() ? RotationDirection::Clockwise : RotationDirection::CounterClockwise,
                               error);
        break;
      }
      case 6:
        h.driver.cancelMotion("fuzz");
        break;
      case 7: {
        // Clock steps: mostly the feedback period, sometimes back or far ahead.
        const int kind = in.ConsumeIntegralInRange<int>(0, 9);
        if (kind == 0)
          h.now -= in.ConsumeFloatingPointInRange<double>(0.0, 1000.0);
        else if (kind == 1)
          h.now += in.ConsumeFloatingPointInRange<double>(0.0, 1000.0);
        else
          h.now += in.ConsumeFloatingPointInRange<double>(0.0, 0.1);
        break;
      }
      case 8:
        if (in.ConsumeBool())
          h.driver.connected(h.now);
        else
          h.driver.disconnected("fuzz");
        // A new link: what came before says nothing (the model forgets it too).
        h.last_basic_sensors.reset();
        break;
      case 9:
        h.checkTimeouts();
        break;
      default:
        break;
    }
    h.commandAndCheck();
  }

  // The controller alone, with arbitrary poses and times.
  MotionConfig mc = h.config.motion;
  mc.wheel_base = h.config.odometry.wheel_base;
  if (MotionController::validate(mc).empty()) {
    MotionController controller(mc);
    Pose2D pose;
    const bool started =
        in.ConsumeBool() ? controller.startStraight(interesting(in, -5.0, 5.0), pose, 0.0)
                         : controller.startRotate(interesting(in, 0.0, 13.0), RotationDirection::Clockwise, pose, 0.0);
    for (int i = 0; started && i < 50 && in.remaining_bytes() > 0; ++i) {
      pose.x = interesting(in, -10.0, 10.0);
      pose.y = interesting(in, -10.0, 10.0);
      pose.theta = interesting(in, -4.0, 4.0);
      const MotionOutput out = controller.step(pose, interesting(in, -10.0, 100.0));
      const double fastest = fastestWheelSpeed(out.command, mc.wheel_base);
      check(!(fastest > mc.max_linear_speed + 1e-9), "the motion controller asks a wheel beyond its limit");
      check(
          std::isfinite(out.command.linear) && std::isfinite(out.command.angular) || out.state != MotionState::Running,
          "the motion controller asks for a non-finite velocity while running");
    }
  }
  return 0;
}
