#include <cmath>

#include <gtest/gtest.h>

#include "kinect_vo/static_gate.h"
#include "kinect_vo/visual_odometry.h"
#include "synthetic_scene.h"

using namespace kinect_vo;
using kinect_vo::testing::SyntheticScene;

namespace {

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

const SyntheticScene& scene() { return kinect_vo::testing::sharedScene(); }

}  // namespace

TEST(StaticGate, ThresholdsOnTranslationAndRotation) {
  StaticGateParams p;
  const Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  EXPECT_TRUE(isStatic(a, translation(0.002, 0, 0), p));
  EXPECT_FALSE(isStatic(a, translation(0.006, 0, 0), p));
  Eigen::Isometry3d turned = a;
  turned.linear() = Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_FALSE(isStatic(a, turned, p));
  p.enabled = false;
  EXPECT_FALSE(isStatic(a, translation(0.0001, 0, 0), p));
}

TEST(VisualOdometry, TracksAKnownMotion) {
  VisualOdometry vo(VoConfig::thesis());
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 20; ++i) {
    const FrameResult r = vo.process(scene().render(truth, i / 30.0, 0.002, 2.0, i + 1));
    ASSERT_TRUE(r.tracked()) << i << " " << r.reason;
    EXPECT_TRUE(r.world_T_camera.matrix().allFinite());
    if (i > 0) {
      EXPECT_GT(r.inliers, 50) << i;
    }
    truth = truth * translation(0.02, 0.0, 0.01);
    truth.linear() = truth.linear() * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
  }
  // Last processed frame was rendered at the pose before the final increment.
  Eigen::Isometry3d last = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 19; ++i) {
    last = last * translation(0.02, 0.0, 0.01);
    last.linear() = last.linear() * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
  }
  const Eigen::Isometry3d error = last.inverse() * vo.pose();
  EXPECT_LT(error.translation().norm(), 0.02);
  EXPECT_LT(rotationAngle(error), 1.0 * M_PI / 180);
}

TEST(VisualOdometry, GatingHoldsAStillCamera) {
  VisualOdometry vo(VoConfig::thesis());
  int static_frames = 0;
  for (int i = 0; i < 30; ++i) {
    // Same pose, fresh sensor noise every frame: the estimate jitters, the output must not.
    const FrameResult r = vo.process(scene().render(Eigen::Isometry3d::Identity(), i / 30.0, 0.003, 3.0, 100 + i));
    ASSERT_TRUE(r.tracked()) << i << " " << r.reason;
    if (r.state == TrackingState::kStatic) ++static_frames;
  }
  EXPECT_GE(static_frames, 28);
  EXPECT_LT(vo.pose().translation().norm(), 0.001);
  EXPECT_LT(rotationAngle(vo.pose()), 0.1 * M_PI / 180);
  EXPECT_LE(vo.map().poseCount(), 3u);  // held frames do not pile up in the map
}

TEST(VisualOdometry, GatingStillTracksSlowMotion) {
  VisualOdometry vo(VoConfig::thesis());
  const int frames = 60;
  for (int i = 0; i < frames; ++i) {
    const FrameResult r = vo.process(scene().render(translation(0.001 * i, 0, 0), i / 30.0, 0.001, 1.0, 200 + i));
    ASSERT_TRUE(r.tracked()) << i << " " << r.reason;
  }
  // 1 mm/frame for 59 frames: the held pose may lag by at most the gate's 5 mm.
  EXPECT_NEAR(vo.pose().translation().x(), 0.059, 0.007);
  EXPECT_GT(vo.map().poseCount(), 5u);
}

TEST(VisualOdometry, BadInputIsRejectedOrLostNeverNaN) {
  VisualOdometry vo(VoConfig::thesis());
  RgbdFrame good = scene().render(Eigen::Isometry3d::Identity(), 0.0);
  ASSERT_TRUE(vo.process(good).tracked());

  RgbdFrame zero_depth = good;
  zero_depth.depth = cv::Mat::zeros(good.depth.size(), CV_32FC1);
  FrameResult r = vo.process(zero_depth);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_FALSE(r.reason.empty());

  RgbdFrame few_rows = good;  // the thesis's corrupted frame: depth in only a few rows
  few_rows.depth = cv::Mat::zeros(good.depth.size(), CV_32FC1);
  good.depth.rowRange(200, 204).copyTo(few_rows.depth.rowRange(200, 204));
  r = vo.process(few_rows);
  EXPECT_FALSE(r.state == TrackingState::kTracking && r.inliers < 5);

  RgbdFrame mismatch = good;
  cv::resize(good.depth, mismatch.depth, cv::Size(320, 240));
  EXPECT_EQ(vo.process(mismatch).state, TrackingState::kRejected);

  RgbdFrame no_camera = good;
  no_camera.camera.fx = 0;
  EXPECT_EQ(vo.process(no_camera).state, TrackingState::kRejected);

  RgbdFrame empty;
  EXPECT_EQ(vo.process(empty).state, TrackingState::kRejected);

  RgbdFrame black = good;
  black.bgr.setTo(cv::Scalar::all(0));
  r = vo.process(black);
  EXPECT_EQ(r.state, TrackingState::kLost);

  EXPECT_TRUE(vo.pose().matrix().allFinite());
  EXPECT_LT(vo.pose().translation().norm(), 0.01);
  // After the bad frames, a good one is tracked again and flagged as a recovery.
  r = vo.process(scene().render(Eigen::Isometry3d::Identity(), 1.0, 0.002, 2.0, 9));
  EXPECT_EQ(r.state, TrackingState::kRecovered);
}

TEST(VisualOdometry, ResetStartsOverAtIdentity) {
  VisualOdometry vo(VoConfig::thesis());
  vo.process(scene().render(Eigen::Isometry3d::Identity(), 0.0));
  vo.process(scene().render(translation(0.05, 0, 0), 0.1));
  EXPECT_GT(vo.pose().translation().norm(), 0.03);
  vo.reset();
  EXPECT_FALSE(vo.initialised());
  const FrameResult r = vo.process(scene().render(translation(0.05, 0, 0), 0.2));
  EXPECT_EQ(r.state, TrackingState::kTracking);
  EXPECT_TRUE(r.world_T_camera.isApprox(Eigen::Isometry3d::Identity()));
}
