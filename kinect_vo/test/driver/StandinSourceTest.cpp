#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "standin_source.h"

using namespace kinect_vo::standin;

namespace {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "kinect_standin_test_XXXXXX").string();
    path_ = ::mkdtemp(&tmpl[0]);
  }
  ~TempDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// A two-frame TUM directory at `width` x `height`: colour pure blue (BGR on disk), depth 5000 (1 m at TUM's
// 5000 per metre) with one invalid pixel.
std::string makeTum(const TempDir& dir, int width, int height) {
  const std::string d = dir.path();
  std::system(("mkdir -p '" + d + "/rgb' '" + d + "/depth'").c_str());
  std::ofstream(d + "/dataset.yaml") << "name: tiny_tum\nwidth: " << width << "\nheight: " << height
                                     << "\nfx: 525.0\nfy: 525.0\ncx: 319.5\ncy: 239.5\ndepth_scale: 5000.0\n"
                                        "depth_invalid: 0\ndepth_registered_to_rgb: true\n";
  cv::Mat bgr(height, width, CV_8UC3, cv::Scalar(255, 0, 0));
  cv::Mat depth(height, width, CV_16UC1, cv::Scalar(5000));
  depth.at<uint16_t>(10, 20) = 0;
  for (int i = 0; i < 2; ++i) {
    cv::imwrite(d + "/rgb/" + std::to_string(i) + ".png", bgr);
    cv::imwrite(d + "/depth/" + std::to_string(i) + ".png", depth);
  }
  std::ofstream(d + "/associations.txt") << "1.0 rgb/0.png 1.0 depth/0.png\n1.033 rgb/1.png 1.033 depth/1.png\n";
  return d;
}

StandinConfig configFor(const std::string& dataset) {
  StandinConfig c;
  c.dataset = dataset;
  return c;
}

}  // namespace

TEST(SyntheticScene, RegisteredDepthEdgesAreTheColourEdges) {
  for (std::size_t k : {0u, 7u, 39u}) {
    const SourceFrame f = SyntheticScene::render(k, true);
    ASSERT_EQ(f.rgb.size(), cv::Size(640, 480));
    ASSERT_EQ(f.rgb.type(), CV_8UC3);
    ASSERT_EQ(f.depth_mm.type(), CV_16UC1);
    int mismatched = 0;
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        const bool box_colour = f.rgb.at<cv::Vec3b>(y, x)[0] == 230;
        const bool box_depth = f.depth_mm.at<uint16_t>(y, x) == SyntheticScene::kBoxMm;
        if (box_colour != box_depth) ++mismatched;
      }
    EXPECT_EQ(mismatched, 0) << "frame " << k;
    EXPECT_EQ(f.rgb.at<cv::Vec3b>(240, SyntheticScene::boxLeft(k))[0], 230);
    EXPECT_NE(f.rgb.at<cv::Vec3b>(240, SyntheticScene::boxLeft(k) - 1)[0], 230);
  }
}

TEST(SyntheticScene, UnregisteredDepthIsShiftedByTheBaselineDisparity) {
  const SourceFrame f = SyntheticScene::render(0, false);
  const int left = SyntheticScene::boxLeft(0);
  const int shift = 13;  // 525 px * 0.025 m / 1 m
  EXPECT_EQ(f.depth_mm.at<uint16_t>(240, left + shift), SyntheticScene::kBoxMm);
  EXPECT_NE(f.depth_mm.at<uint16_t>(240, left + shift - 1), SyntheticScene::kBoxMm);
}

TEST(SyntheticScene, BoxMovesFourPixelsPerFrame) {
  EXPECT_EQ(SyntheticScene::boxLeft(1) - SyntheticScene::boxLeft(0), 4);
  EXPECT_EQ(SyntheticScene::boxLeft(40), SyntheticScene::boxLeft(0));
}

TEST(FrameSource, SyntheticHasTheKinectFieldOfViewAndSharesFrames) {
  FrameSource source;
  ASSERT_EQ(source.open(configFor("synthetic")), "");
  EXPECT_EQ(source.size(), 40u);
  EXPECT_NEAR(source.horizontalFov(), 2.0 * std::atan(320.0 / 525.0), 1e-12);
  EXPECT_NEAR(source.verticalFov(), 2.0 * std::atan(240.0 / 525.0), 1e-12);
  auto a = source.get(3, true), b = source.get(3, true), c = source.get(3, false);
  ASSERT_TRUE(a && c);
  EXPECT_EQ(a.get(), b.get());
  EXPECT_NE(a.get(), c.get());
  EXPECT_FALSE(source.get(40, true));
}

TEST(FrameSource, TumDirectoryBecomesRgbAndMillimetres) {
  TempDir dir;
  FrameSource source;
  ASSERT_EQ(source.open(configFor(makeTum(dir, 640, 480))), "");
  EXPECT_EQ(source.size(), 2u);
  EXPECT_EQ(source.name(), "tiny_tum");
  EXPECT_NEAR(source.horizontalFov(), 2.0 * std::atan(320.0 / 525.0), 1e-12);
  auto f = source.get(1, true);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->rgb.at<cv::Vec3b>(5, 5), cv::Vec3b(0, 0, 255));  // blue, in R G B order
  EXPECT_EQ(f->depth_mm.at<uint16_t>(5, 5), 1000);              // 5000 / 5000 m = 1000 mm
  EXPECT_EQ(f->depth_mm.at<uint16_t>(10, 20), 0);               // invalid stays 0
}

TEST(FrameSource, RefusesWhatIsNotAKinect) {
  TempDir dir;
  FrameSource small;
  EXPECT_NE(small.open(configFor(makeTum(dir, 320, 240))).find("640x480"), std::string::npos);
  FrameSource missing;
  EXPECT_NE(missing.open(configFor(dir.path() + "/nowhere")), "");
  FrameSource unset;
  EXPECT_NE(unset.open(configFor("")).find("KINECT_STANDIN_DATASET"), std::string::npos);
}

TEST(StandinConfig, ReadsTheEnvironment) {
  ::setenv("KINECT_STANDIN_DATASET", "synthetic", 1);
  ::setenv("KINECT_STANDIN_LOOP", "0", 1);
  ::setenv("KINECT_STANDIN_DEPTH_DELAY_MS", "12", 1);
  ::setenv("KINECT_STANDIN_UNPLUG_FILE", "unplug.flag", 1);
  ::setenv("KINECT_STANDIN_CORRUPT_EVERY", "5", 1);
  ::setenv("KINECT_STANDIN_FPS", "not a number", 1);
  const StandinConfig c = StandinConfig::fromEnvironment();
  EXPECT_EQ(c.dataset, "synthetic");
  EXPECT_FALSE(c.loop);
  EXPECT_NEAR(c.depth_delay, 0.012, 1e-12);
  EXPECT_EQ(c.unplug_file, "unplug.flag");
  EXPECT_EQ(c.corrupt_every, 5);
  EXPECT_DOUBLE_EQ(c.fps, 30.0);  // unreadable: the default
  EXPECT_LT(c.unplug_at, 0.0);
  for (const char* name : {"KINECT_STANDIN_DATASET", "KINECT_STANDIN_LOOP", "KINECT_STANDIN_DEPTH_DELAY_MS",
                           "KINECT_STANDIN_UNPLUG_FILE", "KINECT_STANDIN_CORRUPT_EVERY", "KINECT_STANDIN_FPS"})
    ::unsetenv(name);
  const StandinConfig d = StandinConfig::fromEnvironment();
  EXPECT_TRUE(d.loop);
  EXPECT_TRUE(d.dataset.empty());
}
