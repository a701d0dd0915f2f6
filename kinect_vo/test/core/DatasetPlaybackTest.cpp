// The DatasetPlayer's order of play: frames, stamps across loops (always increasing), odometry.txt interleaved,
// unreadable frames reported but not fatal.

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "kinect_vo/dataset_playback.h"

using namespace kinect_vo;

namespace {

class PlaybackDir {
 public:
  PlaybackDir() {
    char tmpl[] = "/tmp/kinect_vo_playback_XXXXXX";
    path_ = ::mkdtemp(tmpl);
    std::system(("mkdir -p '" + path_ + "/rgb' '" + path_ + "/depth'").c_str());
    std::ofstream(path_ + "/dataset.yaml") << "name: tiny\nwidth: 16\nheight: 12\nfx: 20.0\nfy: 20.0\ncx: 8\ncy: 6\n"
                                              "depth_scale: 5000.0\ndepth_invalid: 0\n";
    cv::imwrite(path_ + "/rgb/0.png", cv::Mat(12, 16, CV_8UC3, cv::Scalar(1, 2, 3)));
    cv::imwrite(path_ + "/depth/0.png", cv::Mat(12, 16, CV_16UC1, cv::Scalar(5000)));
    // Three frames 0.1 s apart; the second one's colour is missing.
    std::ofstream(path_ + "/associations.txt") << "10.0 rgb/0.png 10.0 depth/0.png\n"
                                                  "10.1 rgb/missing.png 10.1 depth/0.png\n"
                                                  "10.2 rgb/0.png 10.2 depth/0.png\n";
    std::ofstream(path_ + "/odometry.txt") << "9.95 0 0 0\n10.05 0.1 0 0\nbroken line\n10.15 0.2 0 0\n10.25 0.3 0 0\n";
  }
  ~PlaybackDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace

TEST(DatasetPlayback, PlaysInOrderWithOdometryAndReasons) {
  PlaybackDir dir;
  DatasetPlayback playback;
  std::string notes;
  ASSERT_EQ(playback.open(dir.path(), PlaybackOptions(), notes), "");
  EXPECT_NE(notes.find("odometry.txt: 1 lines skipped"), std::string::npos) << notes;
  EXPECT_EQ(playback.odometryCount(), 4u);
  EXPECT_DOUBLE_EQ(playback.firstStamp(), 10.0);
  DatasetPlayback::Item item;
  ASSERT_TRUE(playback.next(item));
  EXPECT_EQ(item.index, 0);
  EXPECT_EQ(item.error, "");
  EXPECT_EQ(item.frame->bgr.cols, 16);
  EXPECT_DOUBLE_EQ(item.stamp, 10.0);
  ASSERT_EQ(item.odometry.size(), 1u);  // 9.95 is due before the first frame
  ASSERT_TRUE(playback.next(item));
  EXPECT_NE(item.error, "");  // missing colour: reported, playback goes on
  EXPECT_DOUBLE_EQ(item.stamp, 10.1);
  EXPECT_EQ(item.odometry.size(), 1u);  // 10.05: base poses go out even when the frame cannot
  ASSERT_TRUE(playback.next(item));
  EXPECT_EQ(item.error, "");
  EXPECT_EQ(item.odometry.size(), 1u);  // 10.15; 10.25 comes after the last frame and is never due
  EXPECT_FALSE(playback.next(item));
  EXPECT_EQ(playback.passes(), 1);
}

TEST(DatasetPlayback, LoopsKeepTimeRunningForward) {
  PlaybackDir dir;
  PlaybackOptions options;
  options.loop = true;
  options.loop_count = 3;
  options.stamp_offset = 100.0;
  options.preload = true;
  DatasetPlayback playback;
  std::string notes;
  ASSERT_EQ(playback.open(dir.path(), options, notes), "");
  EXPECT_NE(notes.find("frame 1:"), std::string::npos) << notes;  // the preload names the unreadable frame
  DatasetPlayback::Item item;
  std::vector<double> stamps;
  std::size_t odometry = 0;
  while (playback.next(item)) {
    stamps.push_back(item.stamp);
    odometry += item.odometry.size();
  }
  ASSERT_EQ(stamps.size(), 9u);
  EXPECT_EQ(playback.passes(), 3);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_GT(stamps[i], stamps[i - 1]) << i;
  // A pass is the span (0.2 s) plus one period (0.1 s): the second pass starts at 10.3 + the offset.
  EXPECT_NEAR(stamps[3], 110.3, 1e-9);
  EXPECT_EQ(odometry, 9u);  // three base poses due per pass
}

TEST(DatasetPlayback, StartAndEndAreClamped) {
  PlaybackDir dir;
  PlaybackOptions options;
  options.start = 2;
  options.end = 99;
  DatasetPlayback playback;
  std::string notes;
  ASSERT_EQ(playback.open(dir.path(), options, notes), "");
  DatasetPlayback::Item item;
  ASSERT_TRUE(playback.next(item));
  EXPECT_EQ(item.index, 2);
  EXPECT_FALSE(playback.next(item));
  EXPECT_NE(playback.open(dir.path() + "/nowhere", options, notes), "");
  EXPECT_NE(playback.open("", options, notes), "");
}
