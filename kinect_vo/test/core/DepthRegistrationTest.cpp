#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "kinect_vo/depth_registration.h"

using namespace kinect_vo;

namespace {

// A depth image of boxes at different distances in front of a wall, and a colour image whose edges are the
// same outlines seen through a known mapping (zoom + shift), as the Kinect's second camera would see them.
RegistrationSample makeSample(const DepthToColourMapping& truth, int seed) {
  cv::RNG rng(seed);
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(3.0));
  cv::Mat colour(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  for (int k = 0; k < 6; ++k) {
    const int x = rng.uniform(40, 500), y = rng.uniform(40, 360), w = rng.uniform(40, 120), h = rng.uniform(40, 100);
    const float z = static_cast<float>(rng.uniform(0.8, 2.5));
    depth(cv::Rect(x, y, w, h)).setTo(z);
    auto to_colour = [&](double u, double v) {
      return cv::Point(
          static_cast<int>(std::lround(truth.centre_u + (u - truth.centre_u) / truth.scale + truth.shift_u)),
          static_cast<int>(std::lround(truth.centre_v + (v - truth.centre_v) / truth.scale + truth.shift_v)));
    };
    cv::rectangle(colour, to_colour(x, y), to_colour(x + w - 1, y + h - 1), cv::Scalar::all(20 + 30 * k), cv::FILLED);
  }
  return {colour, depth};
}

}  // namespace

TEST(DepthRegistration, RecoversAKnownZoomAndShift) {
  DepthToColourMapping truth;
  truth.centre_u = 320;
  truth.centre_v = 240;
  truth.scale = 1.11;
  truth.shift_u = -8;
  truth.shift_v = 2;
  std::vector<RegistrationSample> samples;
  for (int i = 0; i < 6; ++i) samples.push_back(makeSample(truth, i + 1));
  RegistrationEstimate estimate;
  ASSERT_EQ(estimateDepthToColour(samples, 320, 240, estimate), "");
  EXPECT_NEAR(estimate.mapping.scale, 1.11, 0.006);
  EXPECT_NEAR(estimate.mapping.shift_u, -8, 1.0);
  EXPECT_NEAR(estimate.mapping.shift_v, 2, 1.0);
  EXPECT_LT(estimate.edge_distance, 0.5 * estimate.edge_distance_identity);
}

TEST(DepthRegistration, AlreadyRegisteredDataIsNotMoved) {
  DepthToColourMapping identity;
  identity.centre_u = 320;
  identity.centre_v = 240;
  std::vector<RegistrationSample> samples;
  for (int i = 0; i < 4; ++i) samples.push_back(makeSample(identity, 10 + i));
  RegistrationEstimate estimate;
  // Nothing beats no mapping clearly: reported as an error, so the caller keeps the depth as it is.
  EXPECT_NE(estimateDepthToColour(samples, 320, 240, estimate), "");
  EXPECT_NEAR(estimate.mapping.scale, 1.0, 0.006);
}

TEST(DepthRegistration, FlatDepthHasNoEdgesToUse) {
  std::vector<RegistrationSample> samples{
      {cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(50)), cv::Mat(480, 640, CV_32FC1, cv::Scalar(2.0))}};
  RegistrationEstimate estimate;
  EXPECT_NE(estimateDepthToColour(samples, 320, 240, estimate).find("too few"), std::string::npos);
}

TEST(DepthRegistration, RegistrarMovesDepthWhereColourSeesIt) {
  DepthToColourMapping m;
  m.centre_u = 320;
  m.centre_v = 240;
  m.scale = 1.1;
  m.shift_u = -8;
  DepthRegistrar registrar;
  registrar.configure(m, cv::Size(640, 480));
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(0.0));
  depth.at<float>(240, 430) = 1.5f;  // 110 px right of the centre in the depth image
  cv::Mat out;
  registrar.apply(depth, out);
  // Colour sees it at 320 + 110 / 1.1 - 8 = 412.
  EXPECT_FLOAT_EQ(out.at<float>(240, 412), 1.5f);
  EXPECT_EQ(cv::countNonZero(out), 1);
}
