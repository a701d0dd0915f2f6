#include <gtest/gtest.h>

#include "octomap_sink/map_statistics.h"

namespace octomap_sink {
namespace {
TEST(MapStatistics, CountsWindowsAndTheMedianOfTheLastInsertions) {
  MapStatistics stats;
  EXPECT_EQ(stats.medianInsertMs(), 0.0);
  stats.takeWindow(10.0);  // opens the first window
  for (int i = 0; i < 4; ++i) stats.cloudReceived();
  stats.frameSynced(false);
  stats.frameSynced(true);
  stats.frameInserted(2.0);
  stats.frameInserted(4.0);
  stats.frameInserted(3.0);
  stats.frameRejected();
  const MapStatistics::Window w = stats.takeWindow(12.0);
  EXPECT_EQ(w.new_clouds, 4u);
  EXPECT_EQ(w.new_inserted, 3u);
  EXPECT_EQ(w.new_rejected, 1u);
  EXPECT_DOUBLE_EQ(w.insert_hz, 1.5);
  EXPECT_EQ(stats.framesDropped(), 1u);
  EXPECT_DOUBLE_EQ(stats.medianInsertMs(), 3.0);
  EXPECT_EQ(stats.takeWindow(13.0).new_inserted, 0u);  // nothing new since

  // The ring keeps only the last kTimingWindow times.
  for (std::size_t i = 0; i < MapStatistics::kTimingWindow; ++i) stats.frameInserted(10.0);
  EXPECT_DOUBLE_EQ(stats.medianInsertMs(), 10.0);

  std::uint64_t clouds = 0, synced = 0;
  stats.takeInputCounts(clouds, synced);
  EXPECT_EQ(clouds, 4u);
  EXPECT_EQ(synced, 2u);
  stats.takeInputCounts(clouds, synced);
  EXPECT_EQ(clouds, 0u);
}

TEST(ProblemThrottle, RepeatsEveryFiveSecondsAndNewProblemsAtMostOnceASecond) {
  ProblemThrottle throttle;
  const auto t0 = std::chrono::steady_clock::time_point() + std::chrono::hours(1);
  EXPECT_TRUE(throttle.shouldReport("a", t0));
  EXPECT_FALSE(throttle.shouldReport("a", t0 + std::chrono::seconds(2)));
  EXPECT_FALSE(throttle.shouldReport("b", t0 + std::chrono::milliseconds(500)));
  EXPECT_TRUE(throttle.shouldReport("b", t0 + std::chrono::milliseconds(1500)));
  EXPECT_FALSE(throttle.shouldReport("b", t0 + std::chrono::seconds(4)));
  EXPECT_TRUE(throttle.shouldReport("b", t0 + std::chrono::seconds(7)));
}
}  // namespace
}  // namespace octomap_sink
