// Odometry: tick and timestamp wrap, gyro vs encoder heading, plausibility, re-referencing.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/odometry.h"

using namespace kobuki_bridge;

namespace {
constexpr double kTicksPerMetre = kTicksPerWheelRevolution / (2.0 * M_PI * kWheelRadius);  // 11724.4

OdometrySample sample(uint16_t t, uint16_t left, uint16_t right) {
  OdometrySample s;
  s.timestamp = t;
  s.left_encoder = left;
  s.right_encoder = right;
  return s;
}

OdometrySample gyroSample(uint16_t t, uint16_t left, uint16_t right, double angle_deg, double rate_deg = 0.0) {
  OdometrySample s = sample(t, left, right);
  s.has_gyro = true;
  s.gyro_angle = angle_deg * M_PI / 180.0;
  s.gyro_rate = rate_deg * M_PI / 180.0;
  return s;
}

// Drives both wheels by per_step ticks for steps samples of 20 ms.
void drive(DiffDriveOdometry& odo, uint16_t& t, uint16_t& left, uint16_t& right, int left_step, int right_step,
           int steps) {
  for (int i = 0; i < steps; ++i) {
    t = static_cast<uint16_t>(t + 20);
    left = static_cast<uint16_t>(left + left_step);
    right = static_cast<uint16_t>(right + right_step);
    ASSERT_EQ(odo.update(sample(t, left, right)), DiffDriveOdometry::Result::Updated);
  }
}
}  // namespace

TEST(DiffDriveOdometryTest, ConstantsGiveTheReferenceTickScale) {
  DiffDriveOdometry odo;
  EXPECT_NEAR(1.0 / odo.metresPerTick(), 11724.4, 0.1);
  // rad per tick; the reference rounds the gear ratio slightly differently (2e-5 relative)
  EXPECT_NEAR(odo.metresPerTick() / kWheelRadius, 0.002436917, 5e-8);
}

TEST(DiffDriveOdometryTest, WrappedDeltaHandlesBothDirections) {
  EXPECT_EQ(wrappedDelta(5, 65530), 11);
  EXPECT_EQ(wrappedDelta(65530, 5), -11);
  EXPECT_EQ(wrappedDelta(100, 100), 0);
  EXPECT_EQ(wrappedDelta(32767, 0), 32767);
}

TEST(DiffDriveOdometryTest, FirstSampleOnlyReferences) {
  DiffDriveOdometry odo;
  EXPECT_EQ(odo.update(sample(1000, 40000, 123)), DiffDriveOdometry::Result::Referenced);
  EXPECT_EQ(odo.pose().x, 0.0);
  EXPECT_EQ(odo.update(sample(1020, 40000, 123)), DiffDriveOdometry::Result::Updated);
  EXPECT_EQ(odo.pose().x, 0.0);
}

TEST(DiffDriveOdometryTest, StraightOneMetreAcrossTickAndTimestampWrap) {
  OdometryConfig config;
  config.heading_source = HeadingSource::Encoder;
  DiffDriveOdometry odo(config);
  uint16_t t = 65000, left = 60000, right = 60000;
  odo.update(sample(t, left, right));
  // 1 m = 11724.4 ticks; 100 steps of 117 ticks (0.5 m/s for 2 s) then the rest.
  drive(odo, t, left, right, 117, 117, 100);
  const int rest = static_cast<int>(std::lround(kTicksPerMetre)) - 11700;
  drive(odo, t, left, right, rest, rest, 1);
  EXPECT_NEAR(odo.pose().x, 1.0, 1e-4);
  EXPECT_NEAR(odo.pose().y, 0.0, 1e-9);
  EXPECT_NEAR(odo.pose().theta, 0.0, 1e-9);
  EXPECT_NEAR(odo.elapsed(), 101 * 0.020, 1e-9);  // timestamps wrapped at 65536 ms
  EXPECT_LT(left, 60000);                         // the counters did wrap
}

TEST(DiffDriveOdometryTest, BackwardsAcrossZero) {
  DiffDriveOdometry odo;
  uint16_t t = 0, left = 50, right = 50;
  odo.update(sample(t, left, right));
  drive(odo, t, left, right, -100, -100, 10);
  EXPECT_NEAR(odo.pose().x, -1000.0 / kTicksPerMetre, 1e-9);
  EXPECT_NEAR(odo.twist().linear, -100.0 / kTicksPerMetre / 0.02, 1e-9);
}

TEST(DiffDriveOdometryTest, EncoderHeadingFromTickDifference) {
  OdometryConfig config;
  config.heading_source = HeadingSource::Encoder;
  DiffDriveOdometry odo(config);
  uint16_t t = 0, left = 0, right = 0;
  odo.update(sample(t, left, right));
  // Rotate in place by 90 deg: each wheel travels b/2 * pi/2.
  const double arc_ticks = kWheelBase / 2.0 * M_PI / 2.0 * kTicksPerMetre;
  const int steps = 50;
  const int per_step = static_cast<int>(std::lround(arc_ticks / steps));
  drive(odo, t, left, right, -per_step, per_step, steps);
  const double expected = 2.0 * per_step * steps / kTicksPerMetre / kWheelBase;
  EXPECT_NEAR(odo.pose().theta, expected, 1e-9);
  EXPECT_NEAR(odo.pose().theta, M_PI / 2.0, 0.02);  // whole ticks per step
  EXPECT_NEAR(odo.pose().x, 0.0, 1e-9);
  EXPECT_NEAR(odo.twist().angular, 2.0 * per_step / kTicksPerMetre / kWheelBase / 0.02, 1e-9);
}

TEST(DiffDriveOdometryTest, GyroHeadingIsAngleMinusFirstReadingAcrossTheWrap) {
  DiffDriveOdometry odo;  // gyro is the default
  EXPECT_EQ(odo.config().heading_source, HeadingSource::Gyro);
  odo.update(gyroSample(0, 0, 0, 170.0));
  // The wheels say "straight" but the gyro says the base turned by 20 deg across +-180.
  odo.update(gyroSample(100, 10, 10, 179.0, 90.0));
  odo.update(gyroSample(200, 20, 20, -170.0, 100.0));
  EXPECT_NEAR(odo.pose().theta, 20.0 * M_PI / 180.0, 1e-9);
  EXPECT_NEAR(odo.unwrappedHeading(), 20.0 * M_PI / 180.0, 1e-9);
  EXPECT_NEAR(odo.twist().angular, 100.0 * M_PI / 180.0, 1e-9);  // twist from the gyro rate
}

TEST(DiffDriveOdometryTest, EncoderHeadingIsSelectableAndIgnoresTheGyro) {
  OdometryConfig config;
  config.heading_source = HeadingSource::Encoder;
  DiffDriveOdometry odo(config);
  odo.update(gyroSample(0, 0, 0, 0.0));
  odo.update(gyroSample(20, 0, 0, 5.0));
  EXPECT_EQ(odo.pose().theta, 0.0);
}

TEST(DiffDriveOdometryTest, GyroHeadingMakesASquareFromStraightEncoderRuns) {
  DiffDriveOdometry odo;
  uint16_t t = 0;
  uint16_t ticks = 0;
  double angle = 30.0;  // arbitrary first reading
  odo.update(gyroSample(t, ticks, ticks, angle));
  const int per_step = 117;  // ~0.5 m/s
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < 100; ++i) {
      t = static_cast<uint16_t>(t + 20);
      ticks = static_cast<uint16_t>(ticks + per_step);
      ASSERT_EQ(odo.update(gyroSample(t, ticks, ticks, angle)), DiffDriveOdometry::Result::Updated);
    }
    for (int i = 0; i < 20; ++i)  // turn 90 deg in place (encoders held, only the gyro turns)
    {
      t = static_cast<uint16_t>(t + 20);
      angle += 4.5;
      if (angle > 180.0) angle -= 360.0;
      ASSERT_EQ(odo.update(gyroSample(t, ticks, ticks, angle)), DiffDriveOdometry::Result::Updated);
    }
  }
  EXPECT_NEAR(odo.pose().x, 0.0, 1e-9);
  EXPECT_NEAR(odo.pose().y, 0.0, 1e-9);
  EXPECT_NEAR(odo.unwrappedHeading(), 2.0 * M_PI, 1e-9);
  EXPECT_NEAR(odo.travelled(), 4.0 * 100 * per_step / kTicksPerMetre, 1e-9);
}

TEST(DiffDriveOdometryTest, ImplausibleJumpIsRejectedAndReferenceKept) {
  DiffDriveOdometry odo;
  odo.update(sample(0, 1000, 1000));
  odo.update(sample(20, 1010, 1010));
  const double x = odo.pose().x;
  // A corrupted packet claiming 20000 ticks in 20 ms (85 m/s).
  EXPECT_EQ(odo.update(sample(40, 21010, 1020)), DiffDriveOdometry::Result::Rejected);
  EXPECT_EQ(odo.pose().x, x);
  // The next good sample integrates relative to the last good one (two steps of 10 ticks).
  EXPECT_EQ(odo.update(sample(60, 1030, 1030)), DiffDriveOdometry::Result::Updated);
  EXPECT_NEAR(odo.pose().x - x, 20.0 / kTicksPerMetre, 1e-12);
  EXPECT_EQ(odo.rejectedSamples(), 1u);
}

TEST(DiffDriveOdometryTest, TimestampGoingBackwardsIsRejected) {
  DiffDriveOdometry odo;
  odo.update(sample(1000, 0, 0));
  EXPECT_EQ(odo.update(sample(980, 1, 1)), DiffDriveOdometry::Result::Rejected);
  // same timestamp with motion is impossible too
  EXPECT_EQ(odo.update(sample(1000, 5, 5)), DiffDriveOdometry::Result::Rejected);
  EXPECT_EQ(odo.update(sample(1000, 0, 0)), DiffDriveOdometry::Result::Updated);
}

TEST(DiffDriveOdometryTest, RepeatedRejectionsReReference) {
  DiffDriveOdometry odo;
  odo.update(sample(0, 0, 0));
  // The counters jumped for real (e.g. the base rebooted): after max_consecutive_rejections the
  // new counters become the reference instead of freezing odometry forever.
  uint16_t t = 0;
  for (int i = 0; i < odo.config().max_consecutive_rejections; ++i) {
    t = static_cast<uint16_t>(t + 20);
    EXPECT_EQ(odo.update(sample(t, 30000, 30000)), DiffDriveOdometry::Result::Rejected);
  }
  t = static_cast<uint16_t>(t + 20);
  EXPECT_EQ(odo.update(sample(t, 30000, 30000)), DiffDriveOdometry::Result::Referenced);
  t = static_cast<uint16_t>(t + 20);
  EXPECT_EQ(odo.update(sample(t, 30010, 30010)), DiffDriveOdometry::Result::Updated);
  EXPECT_NEAR(odo.pose().x, 10.0 / kTicksPerMetre, 1e-12);
}

TEST(DiffDriveOdometryTest, LongGapReReferences) {
  DiffDriveOdometry odo;
  odo.update(sample(0, 0, 0));
  EXPECT_EQ(odo.update(sample(5000, 9000, 9000)), DiffDriveOdometry::Result::Referenced);
  EXPECT_EQ(odo.pose().x, 0.0);
}

TEST(DiffDriveOdometryTest, ResynchroniseKeepsPoseWhenCountersRestart) {
  DiffDriveOdometry odo;
  odo.update(gyroSample(100, 500, 500, 10.0));
  odo.update(gyroSample(120, 600, 600, 10.0));
  const Pose2D before = odo.pose();
  odo.resynchronise();
  // The base rebooted: counters and gyro restart from zero.
  EXPECT_EQ(odo.update(gyroSample(0, 0, 0, 0.0)), DiffDriveOdometry::Result::Referenced);
  EXPECT_EQ(odo.update(gyroSample(20, 100, 100, 0.0)), DiffDriveOdometry::Result::Updated);
  EXPECT_NEAR(odo.pose().x, before.x + 100.0 / kTicksPerMetre, 1e-12);
  EXPECT_NEAR(odo.pose().theta, before.theta, 1e-12);
}

TEST(DiffDriveOdometryTest, ResetSetsPose) {
  DiffDriveOdometry odo;
  Pose2D p;
  p.x = 1.0;
  p.y = 2.0;
  p.theta = 3.0 * M_PI;
  odo.reset(p);
  EXPECT_NEAR(odo.pose().theta, M_PI, 1e-12);
  odo.update(sample(0, 0, 0));
  odo.update(sample(20, 10, 10));
  EXPECT_NEAR(odo.pose().x, 1.0 - 10.0 / kTicksPerMetre, 1e-9);
}

TEST(DiffDriveOdometryTest, NormalizeAngleRange) {
  EXPECT_NEAR(normalizeAngle(3.0 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(normalizeAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(normalizeAngle(-0.5), -0.5, 1e-12);
  EXPECT_EQ(normalizeAngle(std::nan("")), 0.0);
}
