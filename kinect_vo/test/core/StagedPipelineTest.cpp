#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/visual_odometry.h"
#include "synthetic_scene.h"

using namespace kinect_vo;

TEST(HandoverSlot, ReplaceDropsTheStaleItemAndCloseDrains) {
  HandoverSlot<int> slot;
  EXPECT_FALSE(slot.putReplace(1));
  EXPECT_TRUE(slot.putReplace(2));  // 1 was never taken
  int v = 0;
  ASSERT_TRUE(slot.take(v));
  EXPECT_EQ(v, 2);
  slot.putReplace(3);
  slot.close();
  ASSERT_TRUE(slot.take(v));  // a waiting item survives close
  EXPECT_EQ(v, 3);
  EXPECT_FALSE(slot.take(v));
  EXPECT_FALSE(slot.putWait(4));
}

TEST(StagedPipeline, WithoutDropsGivesExactlyTheSequentialResult) {
  const std::vector<RgbdFrame> input = kinect_vo::testing::slowMotionFrames(25);
  const VoConfig config = VoConfig::defaults();
  VisualOdometry sequential(config);
  std::vector<Eigen::Isometry3d> expected;
  for (const RgbdFrame& f : input) expected.push_back(sequential.process(f).world_T_camera);

  std::mutex m;
  std::vector<std::pair<std::int64_t, Eigen::Isometry3d>> got;
  int mapped = 0;
  {
    StagedPipeline pipeline(
        config, /*drop_when_busy=*/false,
        [&](const PipelineItem& item) {
          std::lock_guard<std::mutex> lock(m);
          got.emplace_back(item.index, item.result.world_T_camera);
        },
        [&](const PipelineItem& item) {
          EXPECT_FALSE(item.features.cloud.empty());
          std::lock_guard<std::mutex> lock(m);
          ++mapped;
        });
    for (std::size_t i = 0; i < input.size(); ++i) {
      RgbdFrame copy = input[i];
      pipeline.submit(static_cast<std::int64_t>(i), std::move(copy));
    }
    pipeline.finish();
    const PipelineCounts c = pipeline.counts();
    EXPECT_EQ(c.submitted, 25);
    EXPECT_EQ(c.dropped_before_frontend + c.dropped_before_estimator + c.dropped_before_map, 0);
  }
  ASSERT_EQ(got.size(), expected.size());
  EXPECT_EQ(mapped, 25);
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].first, static_cast<std::int64_t>(i));
    EXPECT_TRUE(got[i].second.isApprox(expected[i], 1e-12)) << i;  // same seed, same order: identical
  }
}

TEST(StagedPipeline, ABusyStageDropsInsteadOfQueueing) {
  const std::vector<RgbdFrame> input = kinect_vo::testing::slowMotionFrames(12);
  std::int64_t mapped = 0;
  StagedPipeline pipeline(VoConfig::defaults(), /*drop_when_busy=*/true, nullptr, [&](const PipelineItem&) {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));  // a map stage far slower than input
    ++mapped;
  });
  for (std::size_t i = 0; i < input.size(); ++i) {
    RgbdFrame copy = input[i];
    pipeline.submit(static_cast<std::int64_t>(i), std::move(copy));
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
  }
  pipeline.finish();
  const PipelineCounts c = pipeline.counts();
  EXPECT_EQ(c.submitted, 12);
  EXPECT_GT(c.dropped_before_map, 0);  // the slow map stage skipped frames...
  EXPECT_EQ(c.estimated + c.dropped_before_frontend + c.dropped_before_estimator, 12);  // ...none lost unaccounted
  EXPECT_EQ(mapped + c.dropped_before_map, c.estimated);
}
