#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>

#include "kinect_vo/matching.h"

using namespace kinect_vo;

namespace {
cv::Mat randomDescriptors(int rows, int bytes, int seed) {
  cv::Mat d(rows, bytes, CV_8U);
  cv::RNG(seed).fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

// Nearest-neighbour distances must equal OpenCV's brute-force matcher, for ORB-sized and other widths.
void expectSameAsOpenCv(int bytes) {
  const cv::Mat query = randomDescriptors(60, bytes, 1), train = randomDescriptors(300, bytes, 2);
  std::vector<DescriptorMatch> ours;
  matchDescriptors(query, train, 100000, ours);
  std::vector<cv::DMatch> reference;
  cv::BFMatcher(cv::NORM_HAMMING).match(query, train, reference);
  ASSERT_EQ(ours.size(), reference.size());
  for (std::size_t i = 0; i < ours.size(); ++i) {
    EXPECT_EQ(ours[i].query, reference[i].queryIdx);
    EXPECT_EQ(ours[i].distance, static_cast<int>(reference[i].distance)) << bytes << " bytes, row " << i;
  }
}
}  // namespace

TEST(Matching, Orb32BytesAgreesWithOpenCv) { expectSameAsOpenCv(32); }
TEST(Matching, OtherWidthsAgreeWithOpenCv) {
  expectSameAsOpenCv(61);  // AKAZE
  expectSameAsOpenCv(64);  // BRISK
}

TEST(Matching, DistanceFilterDropsFarMatches) {
  cv::Mat train = randomDescriptors(50, 32, 3);
  cv::Mat query = train.rowRange(0, 10).clone();
  query.at<uint8_t>(0, 0) ^= 0x0F;  // 4 bits off
  std::vector<DescriptorMatch> out;
  matchDescriptors(query, train, 3, out);
  EXPECT_EQ(out.size(), 9u);  // the 4-bit one is filtered at a threshold of 3
  matchDescriptors(query, train, 4, out);
  ASSERT_EQ(out.size(), 10u);
  EXPECT_EQ(out[0].train, 0);
  EXPECT_EQ(out[0].distance, 4);
  matchDescriptors(cv::Mat(), train, 35, out);
  EXPECT_TRUE(out.empty());
}
