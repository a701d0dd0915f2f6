// The external motion prior (e.g. wheel odometry through the mount): during a loss the pose follows it instead
// of standing still, tracked frames ignore it, and an unusable prior changes nothing.
#include <cmath>

#include <gtest/gtest.h>

#include "kinect_vo/static_gate.h"
#include "kinect_vo/visual_odometry.h"
#include "synthetic_scene.h"

using namespace kinect_vo;
using kinect_vo::testing::SyntheticScene;

namespace {

const SyntheticScene& scene() { return kinect_vo::testing::sharedScene(); }

Eigen::Isometry3d step() {  // per frame: 2 cm forward-right and a small yaw (optical y is down)
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.015, 0.0, 0.01);
  t.linear() = Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return t;
}

RgbdFrame withoutDepth(RgbdFrame frame) {
  frame.depth.setTo(0.0f);
  return frame;
}

struct LossRun {
  Eigen::Isometry3d truth_at_end, pose_at_end;
  FrameResult after_loss;
  std::size_t map_poses_before_loss = 0, map_poses_after_loss = 0;
};

// 8 tracked frames, `lost` frames without depth while the camera keeps moving, then one good frame.
LossRun runWithLoss(int lost, bool with_prior) {
  VisualOdometry vo(VoConfig::defaults());
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  LossRun run;
  int i = 0;
  for (; i < 8; ++i, truth = truth * step())
    EXPECT_TRUE(vo.process(scene().render(truth, i / 30.0, 0.002, 2.0, i + 1)).tracked()) << i;
  run.map_poses_before_loss = vo.map().poseCount();
  const Eigen::Isometry3d prior = step();
  for (int k = 0; k < lost; ++k, ++i, truth = truth * step()) {
    const FrameResult r = vo.process(withoutDepth(scene().render(truth, i / 30.0)), with_prior ? &prior : nullptr);
    EXPECT_EQ(r.state, TrackingState::kLost);
    EXPECT_TRUE(r.world_T_camera.matrix().allFinite());
  }
  run.map_poses_after_loss = vo.map().poseCount();
  run.pose_at_end = vo.pose();
  run.after_loss = vo.process(scene().render(truth, i / 30.0, 0.002, 2.0, 500 + i), with_prior ? &prior : nullptr);
  run.truth_at_end = truth;
  return run;
}

}  // namespace

TEST(MotionPrior, DuringALossThePoseFollowsThePrior) {
  const LossRun run = runWithLoss(6, true);
  // The held pose after the lost frames is the last tracked pose moved by six priors, i.e. one step short of
  // the frame about to come.
  const Eigen::Isometry3d expected = run.truth_at_end * step().inverse();
  EXPECT_LT((expected.inverse() * run.pose_at_end).translation().norm(), 0.01);
  EXPECT_EQ(run.map_poses_after_loss, run.map_poses_before_loss);  // LOST frames never enter the map
  EXPECT_EQ(run.after_loss.state, TrackingState::kRecovered);
  EXPECT_LT((run.truth_at_end.inverse() * run.after_loss.world_T_camera).translation().norm(), 0.01);
}

TEST(MotionPrior, WithoutAPriorThePoseIsHeld) {
  const LossRun run = runWithLoss(6, false);
  // Held at the last tracked frame (frame 7): six steps behind where the camera ended up.
  const double behind = (run.truth_at_end.inverse() * run.pose_at_end).translation().norm();
  EXPECT_GT(behind, 0.08);
  EXPECT_EQ(run.after_loss.state, TrackingState::kRecovered);  // relocalises anyway (every keyframe in the model)
}

TEST(MotionPrior, TrackedFramesIgnoreThePriorAndABadPriorIsIgnored) {
  VisualOdometry with(VoConfig::defaults()), without(VoConfig::defaults());
  Eigen::Isometry3d wrong = Eigen::Isometry3d::Identity();
  wrong.translation() = Eigen::Vector3d(0.5, 0.5, 0.5);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i, truth = truth * step()) {
    const RgbdFrame f = scene().render(truth, i / 30.0, 0.002, 2.0, i + 1);
    const FrameResult a = with.process(f, &wrong), b = without.process(f);
    ASSERT_TRUE(a.tracked() && b.tracked()) << i;
    EXPECT_TRUE(a.world_T_camera.isApprox(b.world_T_camera, 1e-9)) << i;
  }
  Eigen::Isometry3d nan_prior = Eigen::Isometry3d::Identity();
  nan_prior.translation().x() = std::nan("");
  const Eigen::Isometry3d before = with.pose();
  const FrameResult r = with.process(withoutDepth(scene().render(truth, 1.0)), &nan_prior);
  EXPECT_EQ(r.state, TrackingState::kLost);
  EXPECT_TRUE(r.world_T_camera.isApprox(before));
}

TEST(MotionPrior, RejectedFramesMoveWithThePriorToo) {
  VisualOdometry vo(VoConfig::defaults());
  ASSERT_TRUE(vo.process(scene().render(Eigen::Isometry3d::Identity(), 0.0)).tracked());
  RgbdFrame mismatch = scene().render(Eigen::Isometry3d::Identity(), 0.1);
  mismatch.depth = cv::Mat::zeros(240, 320, CV_32FC1);
  const Eigen::Isometry3d prior = step();
  const FrameResult r = vo.process(mismatch, &prior);
  EXPECT_EQ(r.state, TrackingState::kRejected);
  EXPECT_NE(r.reason.find("motion prior"), std::string::npos) << r.reason;
  EXPECT_TRUE(r.world_T_camera.isApprox(prior, 1e-9));
  EXPECT_EQ(vo.map().poseCount(), 1u);
}
