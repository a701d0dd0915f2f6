// Balanced keypoint selection: a small, strongly textured patch must not take every feature.
#include <gtest/gtest.h>

#include <set>

#include <opencv2/imgproc.hpp>

#include "kinect_vo/features.h"

using namespace kinect_vo;

namespace {

// Moderate texture everywhere (random 10 px blocks of grey 70-180), a black-and-white checkerboard in the
// top-left 160x120 px, whose corners score far higher.
cv::Mat sceneWithPoster() {
  cv::Mat blocks(48, 64, CV_8UC1), gray;
  cv::RNG rng(7);
  rng.fill(blocks, cv::RNG::UNIFORM, 70, 180);
  cv::resize(blocks, gray, cv::Size(640, 480), 0, 0, cv::INTER_NEAREST);
  cv::GaussianBlur(gray, gray, cv::Size(3, 3), 0);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) gray.at<uchar>(y, x) = ((x / 6 + y / 6) % 2) ? 255 : 0;
  return gray;
}

struct Extracted {
  FeatureSet features;
  int in_poster = 0;
  std::set<int> cells;  // 8 x 6 grid cells holding at least one keypoint
};

Extracted extract(int balance_cells) {
  FeatureParams params;
  params.max_features = 300;
  params.orb_levels = 4;
  params.balance_cells = balance_cells;
  FeatureExtractor extractor(params);
  const cv::Mat gray = sceneWithPoster();
  const cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
  const cv::Mat depth(gray.size(), CV_32FC1, cv::Scalar(2.0f));
  CameraModel camera;
  camera.fx = camera.fy = 525.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  Extracted out;
  extractor.extract(gray, mask, depth, camera, out.features);
  for (const cv::KeyPoint& kp : out.features.keypoints) {
    if (kp.pt.x < 160 && kp.pt.y < 120) ++out.in_poster;
    out.cells.insert(static_cast<int>(kp.pt.y / 80) * 8 + static_cast<int>(kp.pt.x / 80));
  }
  return out;
}

}  // namespace

TEST(FeatureBalance, OffKeepsTheStrongestWhichCrowdIntoThePoster) {
  const Extracted plain = extract(0);
  ASSERT_GT(plain.features.size(), 100u);
  EXPECT_GT(plain.in_poster, static_cast<int>(plain.features.size()) / 2);
}

TEST(FeatureBalance, OnSpreadsTheFeaturesOverTheImage) {
  const Extracted plain = extract(0), balanced = extract(8);
  ASSERT_EQ(balanced.features.size(), 300u);
  EXPECT_EQ(balanced.features.descriptors.rows, 300);
  // The poster covers 4 of the 48 cells; its share falls to about that when every cell takes its turn.
  EXPECT_LT(balanced.in_poster, static_cast<int>(balanced.features.size()) / 4);
  EXPECT_LT(balanced.in_poster, plain.in_poster / 2);
  EXPECT_GT(balanced.cells.size(), plain.cells.size());
  EXPECT_GE(balanced.cells.size(), 40u);
}
