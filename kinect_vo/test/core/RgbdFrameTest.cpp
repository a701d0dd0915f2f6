#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "kinect_vo/depth_mask.h"
#include "kinect_vo/point_cloud.h"
#include "kinect_vo/rgbd_frame.h"

using namespace kinect_vo;

TEST(DepthConversion, SixteenBitWithTumScale) {
  cv::Mat raw(2, 2, CV_16UC1);
  raw.at<uint16_t>(0, 0) = 5000;
  raw.at<uint16_t>(0, 1) = 0;
  raw.at<uint16_t>(1, 0) = 12500;
  raw.at<uint16_t>(1, 1) = 65535;
  DepthEncoding enc;
  enc.depth_scale = 5000.0;
  cv::Mat m;
  ASSERT_EQ(convertDepthToMetres(raw, enc, m), "");
  ASSERT_EQ(m.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(m.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(m.at<float>(0, 1), 0.0f);
  EXPECT_FLOAT_EQ(m.at<float>(1, 0), 2.5f);
  EXPECT_NEAR(m.at<float>(1, 1), 13.107f, 1e-3);  // 65535 is a value unless declared invalid
  enc.invalid_values = {0, 65535};
  ASSERT_EQ(convertDepthToMetres(raw, enc, m), "");
  EXPECT_FLOAT_EQ(m.at<float>(1, 1), 0.0f);
}

TEST(DepthConversion, MillimetresAndFloatMetres) {
  cv::Mat mm(1, 1, CV_16UC1, cv::Scalar(1234));
  cv::Mat m;
  ASSERT_EQ(convertDepthToMetres(mm, DepthEncoding(), m), "");
  EXPECT_FLOAT_EQ(m.at<float>(0, 0), 1.234f);

  cv::Mat f(1, 4, CV_32FC1);
  f.at<float>(0) = 1.5f;
  f.at<float>(1) = std::numeric_limits<float>::quiet_NaN();
  f.at<float>(2) = std::numeric_limits<float>::infinity();
  f.at<float>(3) = -1.0f;
  ASSERT_EQ(convertDepthToMetres(f, DepthEncoding(), m), "");
  EXPECT_FLOAT_EQ(m.at<float>(0), 1.5f);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(m.at<float>(i), 0.0f) << i;
}

TEST(DepthConversion, RejectsEightBitAndColourDepth) {
  cv::Mat m;
  EXPECT_NE(convertDepthToMetres(cv::Mat(4, 4, CV_8UC1, cv::Scalar(10)), DepthEncoding(), m), "");
  EXPECT_TRUE(m.empty());
  EXPECT_NE(convertDepthToMetres(cv::Mat(4, 4, CV_16UC3), DepthEncoding(), m), "");
  EXPECT_NE(convertDepthToMetres(cv::Mat(), DepthEncoding(), m), "");
  DepthEncoding zero_scale;
  zero_scale.depth_scale = 0.0;
  EXPECT_NE(convertDepthToMetres(cv::Mat(4, 4, CV_16UC1), zero_scale, m), "");
}

TEST(FrameValidation, NamesWhatIsWrong) {
  RgbdFrame f;
  f.camera.fx = f.camera.fy = 525;
  f.camera.cx = 319.5;
  f.camera.cy = 239.5;
  f.bgr = cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0));
  f.depth = cv::Mat(480, 640, CV_32FC1, cv::Scalar(1.0));
  EXPECT_EQ(validateFrame(f), "");
  RgbdFrame mismatch = f;
  mismatch.depth = cv::Mat(240, 320, CV_32FC1, cv::Scalar(1.0));
  EXPECT_NE(validateFrame(mismatch).find("differ in size"), std::string::npos);
  RgbdFrame no_intrinsics = f;
  no_intrinsics.camera.fx = 0;
  EXPECT_NE(validateFrame(no_intrinsics).find("focal"), std::string::npos);
  RgbdFrame wrong_size = f;
  wrong_size.camera.width = 320;
  EXPECT_NE(validateFrame(wrong_size), "");
  RgbdFrame grey = f;
  grey.bgr = cv::Mat(480, 640, CV_8UC1);
  EXPECT_NE(validateFrame(grey), "");
  RgbdFrame empty;
  EXPECT_NE(validateFrame(empty), "");
}

TEST(DepthMask, KeepsValidRangeAndErodesEdges) {
  cv::Mat depth(100, 100, CV_32FC1, cv::Scalar(0.0));
  depth(cv::Rect(20, 20, 60, 60)).setTo(2.0);
  depth.at<float>(50, 50) = 9.0f;  // beyond max_depth
  DepthMaskParams params;
  params.erode_radius = 0;
  cv::Mat mask;
  const double fraction = buildDepthMask(depth, params, mask);
  EXPECT_NEAR(fraction, (3600 - 1) / 10000.0, 1e-9);
  EXPECT_EQ(mask.at<uint8_t>(20, 20), 255);
  EXPECT_EQ(mask.at<uint8_t>(50, 50), 0);
  EXPECT_EQ(mask.at<uint8_t>(10, 10), 0);
  params.erode_radius = 2;
  buildDepthMask(depth, params, mask);
  EXPECT_EQ(mask.at<uint8_t>(20, 20), 0);  // within 2 px of the depth edge
  EXPECT_EQ(mask.at<uint8_t>(30, 30), 255);
  EXPECT_EQ(buildDepthMask(cv::Mat(10, 10, CV_32FC1, cv::Scalar(0.0)), params, mask), 0.0);
}

TEST(OrganisedCloud, BackProjectsWithNaNForInvalid) {
  CameraModel cam;
  cam.width = 4;
  cam.height = 2;
  cam.fx = cam.fy = 2.0;
  cam.cx = 1.0;
  cam.cy = 0.5;
  cv::Mat depth(2, 4, CV_32FC1, cv::Scalar(2.0));
  depth.at<float>(1, 3) = 0.0f;
  cv::Mat cloud;
  EXPECT_EQ(buildOrganisedCloud(depth, cam, cloud), 7);
  const cv::Vec3f p = cloud.at<cv::Vec3f>(0, 3);
  EXPECT_FLOAT_EQ(p[0], (3 - 1.0f) / 2.0f * 2.0f);
  EXPECT_FLOAT_EQ(p[1], (0 - 0.5f) / 2.0f * 2.0f);
  EXPECT_FLOAT_EQ(p[2], 2.0f);
  EXPECT_TRUE(std::isnan(cloud.at<cv::Vec3f>(1, 3)[2]));
}

TEST(CameraModel, UndistortInvertsTheForwardModel) {
  CameraModel cam;
  cam.fx = 517.3;
  cam.fy = 516.5;
  cam.cx = 318.6;
  cam.cy = 255.3;
  cam.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};  // TUM fr1
  const double x = 0.3, y = -0.2;                                         // ideal normalised coordinates
  const double r2 = x * x + y * y;
  const auto& d = cam.distortion;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  const Eigen::Vector2d ideal = cam.undistortPixel(xd * cam.fx + cam.cx, yd * cam.fy + cam.cy);
  EXPECT_NEAR(ideal.x(), x * cam.fx + cam.cx, 0.05);
  EXPECT_NEAR(ideal.y(), y * cam.fy + cam.cy, 0.05);
}
