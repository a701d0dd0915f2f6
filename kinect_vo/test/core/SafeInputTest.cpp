// Issue "Safe on the robot": input from files and from other processes never crashes the core, and is refused
// with a reason. Each test is a trigger that used to crash or misbehave (noted per test), or one a fuzzer found.

#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tum_dataset.h"
#include "synthetic_scene.h"

using namespace kinect_vo;

namespace {

bool contains(const std::string& text, const std::string& needle) { return text.find(needle) != std::string::npos; }

const char* const kGoodYaml = "name: test\nfx: 525\nfy: 525\ncx: 319.5\ncy: 239.5\nwidth: 640\nheight: 480\n";

}  // namespace

// Before: a negative stamp reached ros::Time(double) in the DatasetPlayer's thread, which threw and ended the
// whole manager. Now the line is skipped with the reason and the good lines around it are kept.
TEST(SafeInput, AssociationsWithNegativeOrNonFiniteStampsAreSkipped) {
  std::istringstream in(
      "# t_rgb rgb t_depth depth\n"
      "1.0 rgb/1.png 1.0 depth/1.png\n"
      "-5.0 rgb/2.png -5.0 depth/2.png\n"
      "nan rgb/3.png 3.0 depth/3.png\n"
      "4.0 rgb/4.png inf depth/4.png\n"
      "1e300 rgb/5.png 5.0 depth/5.png\n"
      "6.0 rgb/6.png 6.0 depth/6.png\r\n");
  std::vector<DatasetEntry> entries;
  std::string problem;
  EXPECT_EQ(parseAssociations(in, entries, problem), 4);
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[1].depth_file, "depth/6.png");  // a CRLF line end is not part of the file name
  EXPECT_TRUE(contains(problem, "line 3")) << problem;
  EXPECT_TRUE(contains(problem, "negative")) << problem;
}

// Before: "../../x" or "/etc/x" were opened as given. Now only relative paths without '..' are accepted
// (lexically: a symlinked rgb/ folder stays fine).
TEST(SafeInput, AssociationImagePathsAreRelativeWithoutDotDot) {
  EXPECT_TRUE(isSafeRelativePath("rgb/1.png"));
  EXPECT_TRUE(isSafeRelativePath("rgb/..png"));
  EXPECT_TRUE(isSafeRelativePath("./rgb/1.png"));
  EXPECT_FALSE(isSafeRelativePath("../rgb/1.png"));
  EXPECT_FALSE(isSafeRelativePath("rgb/../../secret.png"));
  EXPECT_FALSE(isSafeRelativePath("rgb/.."));
  EXPECT_FALSE(isSafeRelativePath("/etc/passwd"));
  EXPECT_FALSE(isSafeRelativePath(""));
  EXPECT_FALSE(isSafeRelativePath("rgb/a\x01.png"));

  std::istringstream in(
      "1.0 ../outside.png 1.0 depth/1.png\n2.0 rgb/2.png 2.0 /abs/2.png\n3.0 rgb/3.png 3.0 depth/3.png\n"
      "4.0 rgb/4.png 4.0 depth/4.png extra\n");
  std::vector<DatasetEntry> entries;
  std::string problem;
  EXPECT_EQ(parseAssociations(in, entries, problem), 3);
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_EQ(entries[0].rgb_file, "rgb/3.png");
  EXPECT_TRUE(contains(problem, "'..'")) << problem;
}

// Before: the player parsed odometry.txt itself and handed a negative stamp to ros::Time (throws in its thread).
TEST(SafeInput, OdometryWithBadStampsOrPosesIsSkipped) {
  std::istringstream in(
      "# t x y theta\n"
      "1.0 0 0 0\n"
      "-1.0 0 0 0\n"
      "2.0 nan 0 0\n"
      "3.0 0 1e30 0\n"
      "0.5 0 0 0\n"  // back in time
      "4.0 1 2 0.5\n"
      "garbage\n");
  std::vector<BaseOdometry> poses;
  std::string problem;
  EXPECT_EQ(parseBaseOdometry(in, poses, problem), 5);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_DOUBLE_EQ(poses[1].y, 2.0);
  EXPECT_TRUE(contains(problem, "negative")) << problem;
}

TEST(SafeInput, DatasetYamlRefusesAbsurdValues) {
  DatasetInfo info;
  ASSERT_EQ(parseDatasetInfo(kGoodYaml, "dataset.yaml", info), "");
  const std::string good = kGoodYaml;
  const char* const bad[] = {
      "fx: 0\n",
      "fx: .nan\n",
      "fx: 1e12\n",
      "width: 100000\n",
      "width: -3\n",
      "cx: 1e9\n",
      "depth_scale: 0\n",
      "depth_scale: .inf\n",
      "depth_invalid: [70000]\n",
      "depth_invalid: -1\n",
      "distortion: [.nan]\n",
      "groundtruth: ../../etc/passwd\n",
      "depth_to_rgb: {scale: 1.0, shift_u: .nan}\n",
      "width: 99999999999999999999\n",
  };
  for (const char* line : bad) {
    // A later key overrides nothing in YAML (duplicates are an error or the first wins): replace instead.
    std::string text;
    const std::string key = std::string(line).substr(0, std::string(line).find(':') + 1);
    std::istringstream lines(good);
    std::string l;
    bool replaced = false;
    while (std::getline(lines, l)) {
      if (l.compare(0, key.size(), key) == 0) {
        text += line;
        replaced = true;
      } else {
        text += l + "\n";
      }
    }
    if (!replaced) text += line;
    DatasetInfo refused;
    refused.name = "untouched";
    EXPECT_NE(parseDatasetInfo(text, "dataset.yaml", refused), "") << line;
    EXPECT_EQ(refused.name, "untouched") << line;
  }
  EXPECT_NE(parseDatasetInfo("[1, 2", "dataset.yaml", info), "");
  EXPECT_NE(parseDatasetInfo("", "dataset.yaml", info), "");
}

TEST(SafeInput, CameraModelRefusesZeroOrAbsurdIntrinsics) {
  CameraModel c;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  EXPECT_EQ(c.validate(), "");
  CameraModel bad = c;
  bad.fx = 0.0;
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.fy = 1e9;
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.cx = std::numeric_limits<double>::infinity();
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.cy = -1e6;
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.width = 1 << 20;
  EXPECT_NE(bad.validate(), "");
  bad = c;
  bad.distortion[0] = 1e6;
  EXPECT_NE(bad.validate(), "");
}

// Before: a feature point with z = 0 became an infinite query pixel, and floor(inf) was cast to int
// (undefined behaviour; UBSan reports it). Now such a frame is REJECTED by the estimator, and the guided
// matcher gives an infinite or absurd pixel no cell instead of casting it.
TEST(SafeInput, FeaturePointWithZeroDepthIsRejectedNotProjected) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(3);
  FrameFeatures features;
  FeatureFrontend frontend(VoConfig::defaults());
  frontend.process(frames[1], features);
  ASSERT_GT(features.features.size(), 10u);
  PoseEstimator estimator(VoConfig::defaults());
  FrameFeatures first;
  frontend.process(frames[0], first);
  ASSERT_TRUE(estimator.estimate(first).tracked());
  features.features.points[3].z() = 0.0f;
  const FrameResult r = estimator.estimate(features);
  EXPECT_EQ(r.state, TrackingState::kRejected);
  EXPECT_TRUE(contains(r.reason, "depth")) << r.reason;
  EXPECT_TRUE(r.world_T_camera.matrix().allFinite());
  features.features.points[3].z() = 1.0f;
  EXPECT_TRUE(estimator.estimate(features).tracked());  // the next good frame is processed
}

TEST(SafeInput, GuidedMatchingIgnoresInfiniteAndHugePixels) {
  cv::Mat query(3, 32, CV_8UC1, cv::Scalar(7)), train(2, 32, CV_8UC1, cv::Scalar(7));
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<Eigen::Vector2f> query_pixels = {{inf, 1.0f}, {1e30f, -1e30f}, {10.0f, 10.0f}};
  const std::vector<Eigen::Vector2f> projected = {{-inf, 0.0f}, {11.0f, 10.0f}};
  std::vector<DescriptorMatch> matches;
  matchDescriptorsGuided(query, query_pixels, train, projected, 5.0, 64, matches);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].query, 2);
  EXPECT_EQ(matches[0].train, 1);
}

// Before: an exception in a stage (or its callback) left its thread and ended the process, so the offline runner
// lost every output. Now the pipeline stops with the reason and the caller keeps what was done.
TEST(SafeInput, AStageThatThrowsStopsThePipelineWithTheReason) {
  const std::vector<RgbdFrame> input = kinect_vo::testing::slowMotionFrames(12);
  std::atomic<int> poses{0};
  StagedPipeline pipeline(
      VoConfig::defaults(), /*drop_when_busy=*/false,
      [&](const PipelineItem& item) {
        if (item.index == 4) throw std::runtime_error("injected in the motion callback");
        ++poses;
      },
      [&](const PipelineItem&) {});
  int accepted = 0;
  for (std::size_t i = 0; i < input.size(); ++i) {
    RgbdFrame copy = input[i];
    if (!pipeline.submit(static_cast<std::int64_t>(i), std::move(copy))) break;
    ++accepted;
  }
  pipeline.finish();
  EXPECT_EQ(poses.load(), 4);  // frames 0..3
  EXPECT_TRUE(contains(pipeline.error(), "motion stage failed: injected")) << pipeline.error();
  EXPECT_LE(accepted, 12);
  RgbdFrame late = input[0];
  EXPECT_FALSE(pipeline.submit(99, std::move(late)));
}

TEST(SafeInput, AMapStageThatThrowsStopsThePipelineToo) {
  const std::vector<RgbdFrame> input = kinect_vo::testing::slowMotionFrames(6);
  StagedPipeline pipeline(
      VoConfig::defaults(), /*drop_when_busy=*/false, [](const PipelineItem&) {},
      [](const PipelineItem& item) {
        if (item.index == 2) throw 42;  // not even a std::exception
      });
  for (std::size_t i = 0; i < input.size(); ++i) {
    RgbdFrame copy = input[i];
    if (!pipeline.submit(static_cast<std::int64_t>(i), std::move(copy))) break;
  }
  pipeline.finish();
  EXPECT_TRUE(contains(pipeline.error(), "map stage failed: unknown exception")) << pipeline.error();
}

// Before: every pose kept the ids of all landmarks it observed forever (~2 KB per frame, measured 230 MB per hour
// at 30 Hz with the offline runner's --loops). Culled poses, which nothing reads again, now free them.
TEST(SafeInput, CulledPosesFreeTheirObservations) {
  LandmarkMap map;
  cv::Mat descriptors(2, 32, CV_8UC1, cv::Scalar(1));
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptors, {-1, -1});
  ASSERT_TRUE(map.considerKeyframe(0, LocalModelParams()));
  for (int k = 1; k < 40; ++k) {
    map.addPose(k, Eigen::Translation3d(0.0, 0.0, 0.0) * Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}},
                descriptors, {0, -1});
    map.cullStale(5);
  }
  EXPECT_EQ(map.poseCount(), 40u);
  EXPECT_FALSE(map.poses()[0].landmark_ids.empty());                                    // a keyframe keeps what it saw
  for (int p = 1; p <= 34; ++p) EXPECT_TRUE(map.poses()[p].landmark_ids.empty()) << p;  // older than 5 poses
  for (int p = 35; p < 40; ++p) EXPECT_FALSE(map.poses()[p].landmark_ids.empty()) << p;
  LocalModel model;
  map.extractLocalModel({3, 1}, model);
  EXPECT_FALSE(model.landmark_ids.empty());
}

// Found by the feature_frame fuzzer on its first seed: a landmark projected left of or above the image (a
// normal case) has a negative grid cell, and the cell key shifted that negative value left (undefined
// behaviour, reported by UBSan). Matching across negative cells must work like anywhere else. (Without UBSan
// the old code happened to work; the fuzz target's seed corpus replays the case under UBSan.)
TEST(SafeInput, GuidedMatchingAcrossNegativeCells) {
  cv::Mat query(2, 32, CV_8UC1, cv::Scalar(3)), train(2, 32, CV_8UC1, cv::Scalar(3));
  const std::vector<Eigen::Vector2f> query_pixels = {{-12.0f, -7.0f}, {-200.5f, 40.0f}};
  const std::vector<Eigen::Vector2f> projected = {{-11.0f, -6.0f}, {-201.0f, 41.0f}};
  std::vector<DescriptorMatch> matches;
  matchDescriptorsGuided(query, query_pixels, train, projected, 5.0, 64, matches);
  ASSERT_EQ(matches.size(), 2u);
  for (const DescriptorMatch& m : matches) EXPECT_EQ(m.query, m.train);
}
