// The simulator's error model against the thesis: a 3 m square driven with the motion commands,
// through the real bytes (simulator -> packet finder -> parser -> driver -> command packet ->
// simulator), ends about 150 mm off with encoder heading and about 37 mm off with gyro heading.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/sim/simulated_base.h"

using namespace kobuki_bridge;

namespace {
struct SquareResult {
  bool all_succeeded = true;
  double gyro_error = 0.0;          ///< [m]
  double encoder_error = 0.0;       ///< [m]
  double gyro_heading_error = 0.0;  ///< [rad]
  double duration = 0.0;            ///< simulated [s]
};

double distance(const Pose2D& a, const Pose2D& b) { return std::hypot(a.x - b.x, a.y - b.y); }

SquareResult driveSquare(const sim::SimConfig& sim_config, double side = 3.0) {
  sim::SimulatedBase base(sim_config);
  KobukiDriver driver;
  protocol::PacketFinder finder;
  SquareResult result;
  // 4 x (straight, rotate CCW 90 deg)
  int leg = 0;
  bool leg_started = false;
  double t = 0.0;
  std::vector<uint8_t> payload;
  const double dt = 0.02;
  while (leg < 8 && t < 200.0) {
    const std::vector<uint8_t> bytes = base.step(dt);
    t += dt;
    finder.push(bytes.data(), bytes.size());
    while (finder.next(payload)) {
      protocol::Feedback feedback;
      if (!protocol::parseFeedback(payload.data(), payload.size(), feedback)) continue;
      const auto done = driver.handleFeedback(feedback, t);
      if (done) {
        result.all_succeeded = result.all_succeeded && done->succeeded;
        ++leg;
        leg_started = false;
      }
      if (!leg_started && leg < 8 && driver.firmwareState() == FirmwareState::Accepted) {
        std::string error;
        leg_started = leg % 2 == 0 ? driver.startStraight(side, error)
                                   : driver.startRotate(M_PI / 2.0, RotationDirection::CounterClockwise, error);
        EXPECT_TRUE(leg_started) << error;
      }
      const std::vector<uint8_t> command = driver.commandPacket(t);
      base.receive(command.data(), command.size());
    }
  }
  // let the base come to rest
  for (int i = 0; i < 25; ++i) {
    const std::vector<uint8_t> bytes = base.step(dt);
    finder.push(bytes.data(), bytes.size());
    while (finder.next(payload)) {
      protocol::Feedback feedback;
      if (protocol::parseFeedback(payload.data(), payload.size(), feedback)) driver.handleFeedback(feedback, t);
    }
  }
  result.all_succeeded = result.all_succeeded && leg == 8;
  result.gyro_error = distance(driver.gyroOdometry().pose(), base.truePose());
  result.encoder_error = distance(driver.encoderOdometry().pose(), base.truePose());
  result.gyro_heading_error = std::fabs(normalizeAngle(driver.gyroOdometry().pose().theta - base.truePose().theta));
  result.duration = t;
  return result;
}
}  // namespace

TEST(SquareCalibrationTest, DefaultsReproduceTheThesisEndErrors) {
  double gyro_sum = 0.0, encoder_sum = 0.0;
  const int kSeeds = 5;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    sim::SimConfig config;
    config.seed = static_cast<uint32_t>(seed);
    const SquareResult r = driveSquare(config);
    ASSERT_TRUE(r.all_succeeded) << "seed " << seed;
    std::printf("seed %d: gyro end error %.1f mm (heading %.2f deg), encoder end error %.1f mm, %.1f s\n", seed,
                r.gyro_error * 1000.0, r.gyro_heading_error * 180.0 / M_PI, r.encoder_error * 1000.0, r.duration);
    EXPECT_LT(r.gyro_error, 0.05);
    EXPECT_LT(r.gyro_heading_error, 2.0 * M_PI / 180.0);
    EXPECT_GT(r.encoder_error, 2.0 * r.gyro_error);
    gyro_sum += r.gyro_error;
    encoder_sum += r.encoder_error;
  }
  const double gyro_mean = gyro_sum / kSeeds, encoder_mean = encoder_sum / kSeeds;
  std::printf("mean: gyro %.1f mm, encoder %.1f mm\n", gyro_mean * 1000.0, encoder_mean * 1000.0);
  EXPECT_NEAR(gyro_mean, 0.037, 0.010);
  EXPECT_NEAR(encoder_mean, 0.150, 0.030);
}

TEST(SquareCalibrationTest, WithoutErrorsBothOdometriesAreExact) {
  sim::SimConfig config;
  config.wheel_slip = config.rotation_slip = config.slip_noise = 0.0;
  config.gyro_bias = config.gyro_noise = 0.0;
  const SquareResult r = driveSquare(config);
  ASSERT_TRUE(r.all_succeeded);
  // only tick and 0.01 deg quantisation remain
  EXPECT_LT(r.gyro_error, 0.005);
  EXPECT_LT(r.encoder_error, 0.005);
}

TEST(SquareCalibrationTest, GyroBiasIsWhatHurtsGyroOdometry) {
  sim::SimConfig config;
  config.gyro_bias *= 3.0;
  const SquareResult r = driveSquare(config);
  ASSERT_TRUE(r.all_succeeded);
  EXPECT_GT(r.gyro_error, 0.08);
}
