#include <gtest/gtest.h>

#include "kinect_vo/contrast.h"

using namespace kinect_vo;

namespace {
cv::Mat darkGradient() {
  cv::Mat bgr(120, 160, CV_8UC3);
  for (int r = 0; r < bgr.rows; ++r)
    for (int c = 0; c < bgr.cols; ++c) bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(c / 8, c / 8, (c + r) / 10);
  return bgr;
}
// An under-exposed textured scene: random 4x4 blocks with grey levels 0..24.
cv::Mat darkTexture() {
  cv::Mat grey(120, 160, CV_8UC1);
  cv::RNG rng(5);
  for (int r = 0; r < grey.rows; r += 4)
    for (int c = 0; c < grey.cols; c += 4) grey(cv::Rect(c, r, 4, 4)).setTo(rng.uniform(0, 25));
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}
// Mean absolute Laplacian: how much local contrast corner detectors get to see.
double localContrast(const cv::Mat& grey) {
  cv::Mat lap;
  cv::Laplacian(grey, lap, CV_32F);
  return cv::mean(cv::abs(lap))[0];
}
}  // namespace

TEST(ContrastEnhancer, OffGivesPlainGrey) {
  ContrastParams p;
  p.mode = ClaheMode::kOff;
  ContrastEnhancer e(p);
  cv::Mat grey, expected;
  EXPECT_FALSE(e.apply(darkGradient(), grey));
  cv::cvtColor(darkGradient(), expected, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::norm(grey, expected, cv::NORM_INF), 0.0);
}

TEST(ContrastEnhancer, OnStretchesADarkImage) {
  ContrastParams p;
  p.mode = ClaheMode::kOn;
  ContrastEnhancer on(p);
  p.mode = ClaheMode::kOff;
  ContrastEnhancer off(p);
  cv::Mat a, b;
  EXPECT_TRUE(on.apply(darkTexture(), a));
  off.apply(darkTexture(), b);
  ASSERT_EQ(a.type(), CV_8UC1);
  EXPECT_GT(localContrast(a), 2.0 * localContrast(b));
}

TEST(ContrastEnhancer, AutoFollowsTheFeatureCount) {
  ContrastParams p;
  p.mode = ClaheMode::kAuto;
  p.auto_min_features = 300;
  ContrastEnhancer e(p);
  cv::Mat grey;
  EXPECT_TRUE(e.apply(darkGradient(), grey));  // no count yet: enhance
  e.reportFeatureCount(450);
  EXPECT_FALSE(e.apply(darkGradient(), grey));
  e.reportFeatureCount(120);
  EXPECT_TRUE(e.apply(darkGradient(), grey));
}

// The L-only conversion must equal OpenCV's CIELAB L for every one of the 2^24 colours, so CLAHE (and all
// that follows) sees exactly the image it saw when the whole CIELAB image was computed.
TEST(ContrastEnhancer, LightnessEqualsOpenCvLabForEveryColour) {
  ASSERT_TRUE(lightnessTablesMatchOpenCv());  // else the comparison below would be OpenCV against itself
  cv::Mat every(4096, 4096, CV_8UC3);
  for (int r = 0; r < every.rows; ++r) {
    cv::Vec3b* row = every.ptr<cv::Vec3b>(r);
    for (int c = 0; c < every.cols; ++c) {
      const int colour = r * every.cols + c;
      row[c] = cv::Vec3b(colour & 0xFF, (colour >> 8) & 0xFF, (colour >> 16) & 0xFF);
    }
  }
  cv::Mat lab, expected, lightness;
  cv::cvtColor(every, lab, cv::COLOR_BGR2Lab);
  cv::extractChannel(lab, expected, 0);
  bgrToLightness(every, lightness);
  ASSERT_EQ(lightness.type(), CV_8UC1);
  ASSERT_EQ(lightness.size(), every.size());
  cv::Mat differ = expected != lightness;
  EXPECT_EQ(cv::countNonZero(differ), 0);
}

TEST(ContrastEnhancer, ClaheOutputEqualsClaheOnTheFullLabConversion) {
  cv::Mat bgr(120, 160, CV_8UC3);
  cv::RNG(7).fill(bgr, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(bgr, bgr, cv::Size(5, 5), 1.5);  // some structure for CLAHE's tiles
  ContrastParams p;
  p.mode = ClaheMode::kOn;
  ContrastEnhancer e(p);
  cv::Mat grey;
  ASSERT_TRUE(e.apply(bgr, grey));
  cv::Mat lab, channels[3], expected;
  cv::cvtColor(bgr, lab, cv::COLOR_BGR2Lab);
  cv::split(lab, channels);
  cv::createCLAHE(p.clip_limit, cv::Size(p.tile_grid, p.tile_grid))->apply(channels[0], expected);
  EXPECT_EQ(cv::norm(grey, expected, cv::NORM_INF), 0.0);
}

TEST(ContrastEnhancer, LightnessOfOtherTypesGoesThroughOpenCv) {
  cv::Mat bgra(10, 12, CV_8UC4, cv::Scalar(30, 140, 220, 255)), lab, expected, lightness;
  cv::cvtColor(bgra, lab, cv::COLOR_BGR2Lab);
  cv::extractChannel(lab, expected, 0);
  bgrToLightness(bgra, lightness);
  EXPECT_EQ(cv::norm(lightness, expected, cv::NORM_INF), 0.0);
}
