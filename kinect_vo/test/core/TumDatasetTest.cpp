#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "kinect_vo/tum_dataset.h"

using namespace kinect_vo;

namespace {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/kinect_vo_test_XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string makeDataset(const TempDir& dir, const std::string& invalid) {
  const std::string d = dir.path();
  std::system(("mkdir -p '" + d + "/rgb' '" + d + "/depth'").c_str());
  write(d + "/dataset.yaml",
        "name: tiny\nwidth: 64\nheight: 48\nfx: 50.0\nfy: 50.0\ncx: 32\ncy: 24\n"
        "distortion: [0.1, 0, 0, 0, 0]\ndepth_scale: 5000.0\ndepth_invalid: " +
            invalid + "\n");
  cv::Mat rgb(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  cv::Mat depth(48, 64, CV_16UC1, cv::Scalar(10000));
  depth.at<uint16_t>(0, 0) = 65535;
  cv::imwrite(d + "/rgb/0.png", rgb);
  cv::imwrite(d + "/depth/0.png", depth);
  cv::imwrite(d + "/depth/8bit.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(5)));
  // A truncated PNG: the first 100 bytes of a real one.
  std::ifstream full(d + "/rgb/0.png", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(full)), std::istreambuf_iterator<char>());
  write(d + "/rgb/truncated.png", bytes.substr(0, 100));
  write(d + "/associations.txt",
        "# t_rgb rgb t_depth depth\n"
        "1.0 rgb/0.png 1.0 depth/0.png\n"
        "this line is broken\n"
        "2.0 rgb/missing.png 2.0 depth/0.png\n"
        "3.0 rgb/truncated.png 3.0 depth/0.png\n"
        "4.0 rgb/0.png 4.0 depth/8bit.png\n");
  return d;
}

}  // namespace

TEST(TumDataset, ReadsInfoAndFrames) {
  TempDir dir;
  TumDataset ds;
  ASSERT_EQ(ds.open(makeDataset(dir, "[0, 65535]")), "");
  EXPECT_EQ(ds.size(), 4u);
  EXPECT_EQ(ds.skippedLines(), 1);
  EXPECT_EQ(ds.info().name, "tiny");
  EXPECT_DOUBLE_EQ(ds.info().camera.distortion[0], 0.1);
  EXPECT_EQ(ds.info().depth.invalid_values, (std::vector<int>{0, 65535}));
  RgbdFrame f;
  ASSERT_EQ(ds.load(0, f), "");
  EXPECT_DOUBLE_EQ(f.stamp, 1.0);
  EXPECT_FLOAT_EQ(f.depth.at<float>(1, 1), 2.0f);
  EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(f.camera.width, 64);
}

TEST(TumDataset, ScalarInvalidValue) {
  TempDir dir;
  TumDataset ds;
  ASSERT_EQ(ds.open(makeDataset(dir, "0")), "");
  EXPECT_EQ(ds.info().depth.invalid_values, (std::vector<int>{0}));
}

TEST(TumDataset, BadFilesGiveReasonsNotCrashes) {
  TempDir dir;
  TumDataset ds;
  ASSERT_EQ(ds.open(makeDataset(dir, "0")), "");
  RgbdFrame f;
  EXPECT_NE(ds.load(1, f).find("missing"), std::string::npos);
  EXPECT_NE(ds.load(2, f).find("cannot decode"), std::string::npos);
  EXPECT_NE(ds.load(3, f).find("8-bit"), std::string::npos);
  EXPECT_NE(ds.load(99, f), "");
}

TEST(TumDataset, MissingOrBrokenYaml) {
  TempDir dir;
  TumDataset ds;
  EXPECT_NE(ds.open(dir.path()), "");
  write(dir.path() + "/dataset.yaml", "fx: 0\nfy: 0\ncx: 1\ncy: 1\n");
  EXPECT_NE(ds.open(dir.path()).find("focal"), std::string::npos);
  write(dir.path() + "/dataset.yaml", "fx: [\n");
  EXPECT_NE(ds.open(dir.path()), "");
}
