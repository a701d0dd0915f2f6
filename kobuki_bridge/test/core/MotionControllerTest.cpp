// The motion commands against a simple lagging unicycle plant stepped at the feedback rate.
#include <gtest/gtest.h>

#include <cmath>

#include "kobuki_bridge/motion_controller.h"

using namespace kobuki_bridge;

namespace {
constexpr double kDt = 0.02;  // [s]

// Unicycle whose velocities follow the command with a first-order lag [s].
struct Plant {
  Pose2D pose;
  double v = 0.0, w = 0.0;
  double tau = 0.05;
  double yaw_disturbance = 0.0;  // [rad/s]
  void step(const Twist2D& command) {
    const double a = kDt / (tau + kDt);
    v += a * (command.linear - v);
    w += a * (command.angular - w);
    pose.x += v * kDt * std::cos(pose.theta);
    pose.y += v * kDt * std::sin(pose.theta);
    pose.theta = normalizeAngle(pose.theta + (w + yaw_disturbance) * kDt);
  }
};

struct RunResult {
  MotionState state = MotionState::Running;
  double duration = 0.0;
  double max_linear = 0.0;
  double max_angular = 0.0;
  std::vector<Twist2D> commands;
};

RunResult run(MotionController& controller, Plant& plant, double max_time = 60.0) {
  RunResult result;
  double t = 0.0;
  while (t < max_time) {
    const MotionOutput out = controller.step(plant.pose, t);
    result.commands.push_back(out.command);
    result.max_linear = std::max(result.max_linear, std::fabs(out.command.linear));
    result.max_angular = std::max(result.max_angular, std::fabs(out.command.angular));
    if (out.state != MotionState::Running) {
      result.state = out.state;
      result.duration = t;
      break;
    }
    plant.step(out.command);
    t += kDt;
  }
  // let the lag settle with zero command, as the base would
  for (int i = 0; i < 20; ++i) plant.step(Twist2D());
  return result;
}
}  // namespace

TEST(MotionControllerTest, StraightThreeMetresConvergesWithinLimits) {
  MotionController controller;
  Plant plant;
  ASSERT_TRUE(controller.startStraight(3.0, plant.pose, 0.0));
  const RunResult r = run(controller, plant);
  ASSERT_EQ(r.state, MotionState::Succeeded) << controller.message();
  EXPECT_NEAR(plant.pose.x, 3.0, 0.005);
  EXPECT_NEAR(plant.pose.y, 0.0, 1e-6);
  EXPECT_LE(r.max_linear, 0.4 + 1e-12);
  EXPECT_GT(r.max_linear, 0.39);           // it does reach the limit on a long run
  EXPECT_LT(r.duration, 3.0 / 0.4 + 4.0);  // close to the ideal 7.5 s
}

TEST(MotionControllerTest, StraightStartsWithARamp) {
  MotionController controller;
  Plant plant;
  controller.startStraight(2.0, plant.pose, 0.0);
  const RunResult r = run(controller, plant);
  ASSERT_GT(r.commands.size(), 40u);
  const double accel = controller.config().linear_acceleration;
  EXPECT_LE(r.commands[0].linear, controller.config().min_linear_speed + 1e-12);
  for (std::size_t i = 1; i < 40; ++i) {
    EXPECT_GE(r.commands[i].linear, r.commands[i - 1].linear - 1e-12) << i;
    EXPECT_LE(r.commands[i].linear, std::max(controller.config().min_linear_speed, accel * i * kDt) + 1e-9) << i;
  }
}

TEST(MotionControllerTest, BackwardsHalfMetre) {
  MotionController controller;
  Plant plant;
  plant.pose.theta = 1.0;
  controller.startStraight(-0.5, plant.pose, 10.0);
  // time runs from 10 s here: the controller must only use differences
  RunResult r;
  double t = 10.0;
  MotionOutput out;
  do {
    out = controller.step(plant.pose, t);
    plant.step(out.command);
    t += kDt;
  } while (out.state == MotionState::Running && t < 40.0);
  ASSERT_EQ(out.state, MotionState::Succeeded);
  EXPECT_NEAR(plant.pose.x, -0.5 * std::cos(1.0), 0.005);
  EXPECT_NEAR(plant.pose.y, -0.5 * std::sin(1.0), 0.005);
}

TEST(MotionControllerTest, StraightHoldsTheStartHeadingAgainstDrift) {
  MotionController controller;
  Plant plant;
  plant.yaw_disturbance = 0.05;  // a pulling wheel [rad/s]
  controller.startStraight(3.0, plant.pose, 0.0);
  // Without the heading hold the drift would be 0.05 rad/s * ~9 s = 0.45 rad; with it the steady
  // error is disturbance / gain = 0.017 rad (checked right at the goal, before the drift goes on).
  MotionOutput out;
  double t = 0.0;
  do {
    out = controller.step(plant.pose, t);
    plant.step(out.command);
    t += kDt;
  } while (out.state == MotionState::Running && t < 60.0);
  ASSERT_EQ(out.state, MotionState::Succeeded);
  EXPECT_LT(std::fabs(plant.pose.theta), 0.025);
  EXPECT_LT(std::fabs(plant.pose.y), 0.06);
}

TEST(MotionControllerTest, RotateCounterClockwiseQuarterTurn) {
  MotionController controller;
  Plant plant;
  ASSERT_TRUE(controller.startRotate(M_PI / 2.0, RotationDirection::CounterClockwise, plant.pose, 0.0));
  const RunResult r = run(controller, plant);
  ASSERT_EQ(r.state, MotionState::Succeeded);
  EXPECT_NEAR(plant.pose.theta, M_PI / 2.0, 0.01);
  EXPECT_LE(r.max_angular, 0.5 * M_PI + 1e-12);
  EXPECT_EQ(r.max_linear, 0.0);
}

TEST(MotionControllerTest, RotateClockwiseQuarterTurn) {
  MotionController controller;
  Plant plant;
  plant.pose.theta = 3.0;  // crosses the +-pi wrap on the way? no: 3.0 - pi/2 stays inside
  controller.startRotate(M_PI / 2.0, RotationDirection::Clockwise, plant.pose, 0.0);
  const RunResult r = run(controller, plant);
  ASSERT_EQ(r.state, MotionState::Succeeded);
  EXPECT_NEAR(plant.pose.theta, 3.0 - M_PI / 2.0, 0.01);
}

TEST(MotionControllerTest, RotateMoreThanOneTurnAcrossTheWrap) {
  MotionController controller;
  Plant plant;
  plant.pose.theta = 2.5;
  const double angle = 2.5 * M_PI;  // 450 deg
  controller.startRotate(angle, RotationDirection::CounterClockwise, plant.pose, 0.0);
  const RunResult r = run(controller, plant);
  ASSERT_EQ(r.state, MotionState::Succeeded);
  EXPECT_NEAR(normalizeAngle(plant.pose.theta - (2.5 + angle)), 0.0, 0.01);
  EXPECT_NEAR(controller.step(plant.pose, 100.0).progress, angle, 0.005);
}

TEST(MotionControllerTest, OvershootDrivesBack) {
  MotionController controller;
  Pose2D pose;
  controller.startStraight(1.0, pose, 0.0);
  pose.x = 1.05;  // pushed past the goal, within max_overshoot_distance (0.1 m)
  const MotionOutput out = controller.step(pose, 1.0);
  EXPECT_EQ(out.state, MotionState::Running);
  EXPECT_LT(out.command.linear, 0.0);
  EXPECT_NEAR(out.remaining, -0.05, 1e-12);
}

TEST(MotionControllerTest, TimesOutWhenTheBaseDoesNotMove) {
  MotionController controller;
  Pose2D stuck;
  controller.startStraight(1.0, stuck, 0.0);
  MotionOutput out;
  double t = 0.0;
  do {
    out = controller.step(stuck, t);
    t += kDt;
  } while (out.state == MotionState::Running && t < 120.0);
  EXPECT_EQ(out.state, MotionState::Aborted);
  EXPECT_NE(controller.message().find("timed out"), std::string::npos);
  EXPECT_EQ(out.command.linear, 0.0);
  EXPECT_LT(t, 60.0);
}

TEST(MotionControllerTest, CancelStopsAndReportsReason) {
  MotionController controller;
  Pose2D pose;
  controller.startRotate(1.0, RotationDirection::Clockwise, pose, 0.0);
  EXPECT_TRUE(controller.running());
  controller.cancel("bumper pressed");
  EXPECT_EQ(controller.state(), MotionState::Aborted);
  EXPECT_EQ(controller.message(), "bumper pressed");
  const MotionOutput out = controller.step(pose, 0.1);
  EXPECT_EQ(out.command.angular, 0.0);
}

TEST(MotionControllerTest, RejectsInvalidGoalsAndConfigs) {
  MotionController controller;
  Pose2D pose;
  EXPECT_FALSE(controller.startStraight(std::nan(""), pose, 0.0));
  EXPECT_FALSE(controller.startRotate(-1.0, RotationDirection::Clockwise, pose, 0.0));
  EXPECT_EQ(controller.state(), MotionState::Idle);
  EXPECT_TRUE(MotionController::validate(MotionConfig()).empty());
  MotionConfig bad;
  bad.max_linear_speed = -0.4;
  bad.min_angular_speed = 5.0;
  const std::string problems = MotionController::validate(bad);
  EXPECT_NE(problems.find("max_linear_speed"), std::string::npos);
  EXPECT_NE(problems.find("min_angular_speed"), std::string::npos);
}

TEST(MotionControllerTest, LimitsAreParameters) {
  MotionConfig config;
  config.max_linear_speed = 0.2;
  MotionController controller(config);
  Plant plant;
  controller.startStraight(2.0, plant.pose, 0.0);
  const RunResult r = run(controller, plant);
  ASSERT_EQ(r.state, MotionState::Succeeded);
  EXPECT_LE(r.max_linear, 0.2 + 1e-12);
  EXPECT_GT(r.max_linear, 0.19);
}

// Issue 12: the heading correction came on top of the forward speed, so the outer wheel reached
// 0.4 + 0.3 * 0.115 = 0.435 m/s under a 0.4 m/s limit.
TEST(MotionControllerTest, HeadingCorrectionNeverPushesAWheelBeyondTheLimit) {
  MotionConfig config;
  MotionController controller(config);
  Pose2D start;
  ASSERT_TRUE(controller.startStraight(3.0, start, 0.0));
  for (double heading_error : {-0.5, -0.05, 0.0, 0.02, 0.5}) {
    Pose2D pose;
    pose.x = 0.5;
    pose.theta = heading_error;
    const MotionOutput out = controller.step(pose, 2.0);  // ramp done: the P output is at its ceiling
    ASSERT_EQ(out.state, MotionState::Running);
    const double fastest = std::fabs(out.command.linear) + std::fabs(out.command.angular) * config.wheel_base / 2.0;
    EXPECT_LE(fastest, config.max_linear_speed + 1e-12) << heading_error;
    if (heading_error == 0.0) {
      EXPECT_NEAR(out.command.linear, config.max_linear_speed, 1e-12);  // no correction, full speed
    } else if (std::fabs(heading_error) >= 0.5) {
      EXPECT_NEAR(fastest, config.max_linear_speed, 1e-12);  // correction at its limit, forward speed reduced
      EXPECT_NEAR(std::fabs(out.command.angular), config.max_heading_correction, 1e-12);
    }
  }
}

TEST(MotionControllerTest, RotationNeverPushesAWheelBeyondTheLimit) {
  MotionConfig config;
  config.max_linear_speed = 0.05;  // a slow base: 0.5 pi rad/s would need 0.18 m/s at the wheels
  MotionController controller(config);
  ASSERT_TRUE(controller.startRotate(M_PI, RotationDirection::CounterClockwise, Pose2D(), 0.0));
  const MotionOutput out = controller.step(Pose2D(), 2.0);
  EXPECT_LE(std::fabs(out.command.angular) * config.wheel_base / 2.0, config.max_linear_speed + 1e-12);
}

TEST(MotionControllerTest, AbortsWhenTheBaseTravelsBeyondTheGoalPlusTheOvershoot) {
  MotionConfig config;
  MotionController straight(config);
  ASSERT_TRUE(straight.startStraight(0.5, Pose2D(), 0.0));
  Pose2D sideways;  // pushed sideways 0.7 m: projected progress 0, but far from where it should be
  sideways.y = 0.7;
  EXPECT_EQ(straight.step(sideways, 1.0).state, MotionState::Aborted);
  EXPECT_NE(straight.message().find("travelled"), std::string::npos);

  MotionController rotate(config);
  ASSERT_TRUE(rotate.startRotate(0.5, RotationDirection::Clockwise, Pose2D(), 0.0));
  Pose2D turned;  // the wrong way, by more than the goal plus 0.35 rad
  for (double theta = 0.1; theta <= 0.95; theta += 0.1) {
    turned.theta = theta;
    rotate.step(turned, theta);
  }
  EXPECT_EQ(rotate.state(), MotionState::Aborted);
  EXPECT_NE(rotate.message().find("travelled"), std::string::npos);
}

TEST(MotionControllerTest, GoalsBeyondTheLimitsAreRefused) {
  MotionController controller;
  EXPECT_FALSE(controller.startStraight(5.5, Pose2D(), 0.0));
  EXPECT_NE(controller.message().find("max_distance"), std::string::npos);
  EXPECT_FALSE(controller.startRotate(13.0, RotationDirection::Clockwise, Pose2D(), 0.0));
  EXPECT_NE(controller.message().find("max_angle"), std::string::npos);
  EXPECT_FALSE(controller.running());
}
