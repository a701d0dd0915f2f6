// Robustness of the core on a scene with known poses: one corrupted frame of each kind in a moving sequence is
// answered LOST or REJECTED (never NaN, never into the map) and tracking resumes within 3 good frames; after a
// 1 s loss the estimator relocalises on a revisited view within 10 frames at the view's true pose.
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "kinect_vo/static_gate.h"
#include "kinect_vo/visual_odometry.h"
#include "synthetic_scene.h"

using namespace kinect_vo;
using kinect_vo::testing::SyntheticScene;

namespace {

const SyntheticScene& scene() { return kinect_vo::testing::sharedScene(); }

Eigen::Isometry3d truthAt(int i) {  // a slow arc: 8 mm and 0.3 deg per frame
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.008 * i, 0.0, 0.003 * i);
  t.linear() = Eigen::AngleAxisd(0.005 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return t;
}

RgbdFrame goodFrame(int i) { return scene().render(truthAt(i), i / 30.0, 0.002, 2.0, 1000 + i); }

struct Corruption {
  std::string name;
  std::function<void(RgbdFrame&)> apply;
  bool may_be_tracked;  // a degraded but measurable frame may be tracked; an unusable one must not
};

std::vector<Corruption> corruptions() {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  return {
      {"zero depth", [](RgbdFrame& f) { f.depth.setTo(0.0f); }, false},
      {"depth out of range", [](RgbdFrame& f) { f.depth.setTo(12.0f); }, false},
      {"few depth rows",
       [](RgbdFrame& f) {
         cv::Mat keep = f.depth.rowRange(238, 242).clone();
         f.depth.setTo(0.0f);
         keep.copyTo(f.depth.rowRange(238, 242));
       },
       true},
      {"NaN and Inf depth",
       [nan, inf](RgbdFrame& f) {
         // Through the 32FC1 conversion, as a driver's message would arrive.
         cv::Mat raw = f.depth.clone();
         for (int r = 0; r < raw.rows; ++r)
           for (int c = 0; c < raw.cols; ++c)
             if ((r * 7 + c * 13) % 5 == 0) raw.at<float>(r, c) = (c % 2) ? nan : inf;
         ASSERT_EQ(convertDepthToMetres(raw, DepthEncoding(), f.depth), "");
       },
       true},
      {"black colour", [](RgbdFrame& f) { f.bgr.setTo(cv::Scalar::all(0)); }, false},
      {"saturated colour", [](RgbdFrame& f) { f.bgr.setTo(cv::Scalar::all(255)); }, false},
      {"strong blur", [](RgbdFrame& f) { cv::blur(f.bgr, f.bgr, cv::Size(41, 1)); }, true},
      {"size mismatch", [](RgbdFrame& f) { cv::resize(f.depth, f.depth, cv::Size(320, 240)); }, false},
      {"intrinsics zero", [](RgbdFrame& f) { f.camera.fx = f.camera.fy = 0.0; }, false},
      {"NaN stamp", [nan](RgbdFrame& f) { f.stamp = nan; }, false},
      {"empty images",
       [](RgbdFrame& f) {
         f.bgr.release();
         f.depth.release();
       },
       false},
  };
}

}  // namespace

TEST(Robustness, OneCorruptedFrameOfEachKindIsContainedAndTrackingResumesWithin3Frames) {
  for (const Corruption& c : corruptions()) {
    SCOPED_TRACE(c.name);
    VisualOdometry vo(VoConfig::defaults());
    const int bad = 8;
    for (int i = 0; i < bad; ++i) ASSERT_TRUE(vo.process(goodFrame(i)).tracked()) << i;
    const std::size_t poses_before = vo.map().poseCount();
    RgbdFrame frame = goodFrame(bad);
    c.apply(frame);
    const FrameResult r = vo.process(frame);
    EXPECT_TRUE(r.world_T_camera.matrix().allFinite());
    if (!c.may_be_tracked) {
      EXPECT_TRUE(r.state == TrackingState::kLost || r.state == TrackingState::kRejected) << toString(r.state);
      EXPECT_FALSE(r.reason.empty());
      EXPECT_EQ(vo.map().poseCount(), poses_before);  // nothing of it entered the map
    } else if (r.tracked()) {
      EXPECT_LT((truthAt(bad).inverse() * r.world_T_camera).translation().norm(), 0.03);
    }
    int resumed_after = 0;
    for (int i = bad + 1; i <= bad + 3 && resumed_after == 0; ++i)
      if (vo.process(goodFrame(i)).tracked()) resumed_after = i - bad;
    EXPECT_GE(resumed_after, 1) << "not tracked within 3 good frames";
    EXPECT_LT((truthAt(bad + resumed_after).inverse() * vo.pose()).translation().norm(), 0.02);
  }
}

TEST(Robustness, AfterALongLossARevisitRelocalisesWithin10Frames) {
  VisualOdometry vo(VoConfig::defaults());
  std::vector<Eigen::Isometry3d> first_pass;
  for (int i = 0; i <= 40; ++i) {
    const FrameResult r = vo.process(goodFrame(i));
    ASSERT_TRUE(r.tracked()) << i;
    first_pass.push_back(r.world_T_camera);
  }
  // The estimate's world is its first camera; one fixed transform, from frame 0 alone, takes it to the scene's.
  const Eigen::Isometry3d anchor = truthAt(0) * first_pass[0].inverse();
  for (int i = 0; i <= 20; ++i)  // the first pass is where the scene says too
    EXPECT_LT((truthAt(i).inverse() * anchor * first_pass[i]).translation().norm(), 0.02) << i;
  const std::size_t poses = vo.map().poseCount();
  double t = 41 / 30.0;
  for (int k = 0; k < 30; ++k, t += 1 / 30.0) {  // 1 s of frames without depth
    RgbdFrame f = goodFrame(40);
    f.stamp = t;
    f.depth.setTo(0.0f);
    EXPECT_EQ(vo.process(f).state, TrackingState::kLost);
  }
  EXPECT_EQ(vo.map().poseCount(), poses);
  int recovered_at = -1;
  for (int i = 0; i <= 20; ++i, t += 1 / 30.0) {  // back at the start of the path, time running on
    RgbdFrame f = scene().render(truthAt(i), t, 0.002, 2.0, 5000 + i);
    const FrameResult r = vo.process(f);
    if (recovered_at < 0 && r.state == TrackingState::kRecovered) recovered_at = i;
    if (recovered_at >= 0) {
      ASSERT_TRUE(r.tracked()) << i;
      // Against the scene's true pose, not the first pass's: a revisit that repeats a wrong first pass would
      // agree with it.
      const Eigen::Isometry3d error = truthAt(i).inverse() * anchor * r.world_T_camera;
      EXPECT_LT(error.translation().norm(), 0.02) << i;
      EXPECT_LT(rotationAngle(error), 1.0 * M_PI / 180) << i;
    }
  }
  ASSERT_GE(recovered_at, 0);
  EXPECT_LT(recovered_at, 10);
}
