// What motion the hazards still allow.
#include <gtest/gtest.h>

#include "kobuki_bridge/safety.h"

using namespace kobuki_bridge;

namespace {
Twist2D twist(double v, double w) {
  Twist2D t;
  t.linear = v;
  t.angular = w;
  return t;
}
}  // namespace

TEST(SafetyTest, HazardsFromBasicSensorBits) {
  protocol::BasicSensors s;
  EXPECT_FALSE(Hazards::fromBasicSensors(s).any());
  s.bumper = protocol::BasicSensors::kBumperLeft;
  s.wheel_drop = protocol::BasicSensors::kWheelDropRight;
  const Hazards h = Hazards::fromBasicSensors(s);
  EXPECT_TRUE(h.bumper);
  EXPECT_FALSE(h.cliff);
  EXPECT_TRUE(h.wheel_drop);
  EXPECT_EQ(h.describe(), "bumper pressed, wheel lifted");
}

TEST(SafetyTest, ClearAllowsEverything) {
  bool limited = true;
  const Twist2D out = filterVelocity(twist(0.3, -1.0), Hazards(), &limited);
  EXPECT_EQ(out.linear, 0.3);
  EXPECT_EQ(out.angular, -1.0);
  EXPECT_FALSE(limited);
}

TEST(SafetyTest, BumperOrCliffAllowsOnlyStraightReverse) {
  for (int which = 0; which < 2; ++which) {
    Hazards h;
    (which == 0 ? h.bumper : h.cliff) = true;
    bool limited = false;
    Twist2D out = filterVelocity(twist(0.2, 0.5), h, &limited);
    EXPECT_EQ(out.linear, 0.0);
    EXPECT_EQ(out.angular, 0.0);
    EXPECT_TRUE(limited);
    out = filterVelocity(twist(-0.1, 0.0), h, &limited);
    EXPECT_EQ(out.linear, -0.1);
    EXPECT_FALSE(limited);
    out = filterVelocity(twist(-0.1, 0.4), h, &limited);
    EXPECT_EQ(out.linear, -0.1);
    EXPECT_EQ(out.angular, 0.0);
    EXPECT_TRUE(limited);
  }
}

TEST(SafetyTest, LiftedWheelAllowsNothing) {
  Hazards h;
  h.wheel_drop = true;
  bool limited = false;
  const Twist2D out = filterVelocity(twist(-0.1, 0.0), h, &limited);
  EXPECT_EQ(out.linear, 0.0);
  EXPECT_EQ(out.angular, 0.0);
  EXPECT_TRUE(limited);
}
