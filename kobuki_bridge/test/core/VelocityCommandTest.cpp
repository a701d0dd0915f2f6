// Body velocity -> (speed, radius) and back to wheel speeds.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kobuki_bridge/velocity_command.h"

using namespace kobuki_bridge;

TEST(VelocityCommandTest, StraightWhenOmegaIsZero) {
  const auto c = velocityToBaseControl(0.25, 0.0);
  EXPECT_EQ(c.speed, 250);
  EXPECT_EQ(c.radius, 0);
  const auto back = velocityToBaseControl(-0.29, 0.0);  // 0.29 * 1000 is 289.999... in binary
  EXPECT_EQ(back.speed, -290);
}

TEST(VelocityCommandTest, RotateInPlaceUsesRadiusOneAndHalfWheelBaseSpeed) {
  const auto ccw = velocityToBaseControl(0.0, 0.5);
  EXPECT_EQ(ccw.speed, 57);  // 0.230 * 0.5 / 2 = 57.5 mm/s, truncated
  EXPECT_EQ(ccw.radius, 1);
  const auto cw = velocityToBaseControl(0.0, -1.0);
  EXPECT_EQ(cw.speed, -115);
  EXPECT_EQ(cw.radius, 1);
  // |v / omega| <= 1 mm also counts as rotation in place.
  const auto tiny = velocityToBaseControl(0.0005, 1.0);
  EXPECT_EQ(tiny.radius, 1);
  EXPECT_EQ(tiny.speed, 115);
}

TEST(VelocityCommandTest, ArcSendsOuterWheelSpeedAndRadius) {
  // v = 0.2 m/s, omega = 0.5 rad/s: radius 0.4 m, outer (right) wheel 0.5 * (0.4 + 0.115) = 0.2575
  const auto left_turn = velocityToBaseControl(0.2, 0.5);
  EXPECT_EQ(left_turn.radius, 400);
  EXPECT_EQ(left_turn.speed, 257);
  // turning right: radius -0.4 m, outer (left) wheel 0.5 * 0.515 = 0.2575, positive when driving forward
  const auto right_turn = velocityToBaseControl(0.2, -0.5);
  EXPECT_EQ(right_turn.radius, -400);
  EXPECT_EQ(right_turn.speed, 257);
  // reversing while turning: speed negative
  const auto reverse = velocityToBaseControl(-0.2, 0.5);
  EXPECT_EQ(reverse.radius, -400);
  EXPECT_EQ(reverse.speed, -257);
}

TEST(VelocityCommandTest, HugeRadiusDrivesStraight) {
  const auto c = velocityToBaseControl(0.5, 0.00011);  // radius ~4.5 km
  EXPECT_EQ(c.radius, 0);
  EXPECT_EQ(c.speed, 500);
}

TEST(VelocityCommandTest, NonFiniteInputStops) {
  const auto c = velocityToBaseControl(std::numeric_limits<double>::quiet_NaN(), 0.3);
  EXPECT_EQ(c.speed, 0);
  EXPECT_EQ(c.radius, 0);
  const auto d = velocityToBaseControl(0.1, std::numeric_limits<double>::infinity());
  EXPECT_EQ(d.speed, 0);
}

TEST(VelocityCommandTest, SpeedSaturatesAtInt16) {
  const auto c = velocityToBaseControl(100.0, 0.0);
  EXPECT_EQ(c.speed, 32767);
}

TEST(VelocityCommandTest, WheelSpeedsInvertTheCommand) {
  const double b = kWheelBase;
  for (double v : {-0.3, 0.0, 0.15, 0.4})
    for (double w : {-1.2, -0.4, 0.0, 0.3, 1.5}) {
      const auto command = velocityToBaseControl(v, w);
      const auto wheels = baseControlToWheelSpeeds(command);
      const double v_back = (wheels.left + wheels.right) / 2.0;
      const double w_back = (wheels.right - wheels.left) / b;
      // truncation to whole mm/s and mm costs a little
      EXPECT_NEAR(v_back, command.radius == 1 ? 0.0 : v, 0.004) << v << " " << w;
      EXPECT_NEAR(w_back, w, 0.02) << v << " " << w;
    }
}

TEST(VelocityCommandTest, WheelLimitKeepsTheCurveAndStopsOnNonFinite) {
  Twist2D fast;
  fast.linear = 0.6;
  fast.angular = 2.0;  // outer wheel 0.6 + 2.0 * 0.115 = 0.83 m/s
  EXPECT_NEAR(fastestWheelSpeed(fast), 0.83, 1e-12);
  const Twist2D limited = limitWheelSpeed(fast, 0.5);
  EXPECT_NEAR(fastestWheelSpeed(limited), 0.5, 1e-12);
  EXPECT_NEAR(limited.linear / limited.angular, fast.linear / fast.angular, 1e-12);  // same radius
  const Twist2D slow = limitWheelSpeed(limited, 0.7);
  EXPECT_EQ(slow.linear, limited.linear);  // within the limit: unchanged
  EXPECT_EQ(slow.angular, limited.angular);
  Twist2D bad;
  bad.linear = std::nan("");
  EXPECT_EQ(limitWheelSpeed(bad, 0.5).linear, 0.0);
  bad.linear = 0.1;
  bad.angular = std::numeric_limits<double>::infinity();
  const Twist2D stopped = limitWheelSpeed(bad, 0.5);
  EXPECT_EQ(stopped.linear, 0.0);
  EXPECT_EQ(stopped.angular, 0.0);
  EXPECT_EQ(limitWheelSpeed(fast, 0.0).linear, 0.0);  // no valid limit: stop
}
