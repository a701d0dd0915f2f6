// The conversions between messages and core types, without a master.

#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "kinect_vo/ros/conversions.h"

using namespace kinect_vo;
namespace enc = sensor_msgs::image_encodings;

namespace {

sensor_msgs::Image image(const std::string& encoding, int width, int height, int bytes_per_pixel) {
  sensor_msgs::Image m;
  m.encoding = encoding;
  m.width = width;
  m.height = height;
  m.step = width * bytes_per_pixel;
  m.data.assign(m.step * height, 0);
  return m;
}

}  // namespace

TEST(Conversions, ColourEncodings) {
  sensor_msgs::Image rgb = image(enc::RGB8, 4, 2, 3);
  rgb.data[0] = 10, rgb.data[1] = 20, rgb.data[2] = 30;
  cv::Mat bgr;
  ASSERT_EQ(convert::colourToBgr(rgb, bgr), "");
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));

  sensor_msgs::Image same = image(enc::BGR8, 4, 2, 3);
  ASSERT_EQ(convert::colourToBgr(same, bgr), "");
  EXPECT_EQ(bgr.data, same.data.data());  // bgr8 is shared, not copied

  sensor_msgs::Image mono = image(enc::MONO8, 4, 2, 1);
  mono.data[1] = 77;
  ASSERT_EQ(convert::colourToBgr(mono, bgr), "");
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 1), cv::Vec3b(77, 77, 77));

  EXPECT_NE(convert::colourToBgr(image("yuv422", 4, 2, 2), bgr).find("not supported"), std::string::npos);
  sensor_msgs::Image short_data = image(enc::BGR8, 4, 2, 3);
  short_data.data.resize(10);
  EXPECT_NE(convert::colourToBgr(short_data, bgr).find("needs"), std::string::npos);
  sensor_msgs::Image empty = image(enc::BGR8, 0, 0, 3);
  EXPECT_NE(convert::colourToBgr(empty, bgr), "");
}

TEST(Conversions, DepthEncodingsPerRep118) {
  sensor_msgs::Image mm = image(enc::TYPE_16UC1, 3, 1, 2);
  const uint16_t values[3] = {0, 1500, 65535};
  std::memcpy(mm.data.data(), values, sizeof(values));
  cv::Mat depth;
  ASSERT_EQ(convert::depthToMetres(mm, depth), "");
  EXPECT_FLOAT_EQ(depth.at<float>(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(depth.at<float>(0, 1), 1.5f);

  sensor_msgs::Image metres = image(enc::TYPE_32FC1, 3, 1, 4);
  const float f[3] = {NAN, 2.25f, -1.0f};
  std::memcpy(metres.data.data(), f, sizeof(f));
  ASSERT_EQ(convert::depthToMetres(metres, depth), "");
  EXPECT_FLOAT_EQ(depth.at<float>(0, 0), 0.0f);  // NaN -> invalid
  EXPECT_FLOAT_EQ(depth.at<float>(0, 1), 2.25f);
  EXPECT_FLOAT_EQ(depth.at<float>(0, 2), 0.0f);

  EXPECT_NE(convert::depthToMetres(image(enc::MONO8, 3, 1, 1), depth).find("not supported"), std::string::npos);
}

TEST(Conversions, CompressedImages) {
  cv::Mat colour(8, 8, CV_8UC3, cv::Scalar(0, 0, 255));
  sensor_msgs::CompressedImage jpeg;
  jpeg.format = "bgr8; jpeg compressed bgr8";
  cv::imencode(".jpg", colour, jpeg.data);
  cv::Mat bgr;
  ASSERT_EQ(convert::compressedColourToBgr(jpeg, bgr), "");
  EXPECT_GT(bgr.at<cv::Vec3b>(4, 4)[2], 200);

  cv::Mat mm(4, 4, CV_16UC1, cv::Scalar(1234));
  sensor_msgs::CompressedImage png;
  png.format = "16UC1; compressedDepth png";
  std::vector<uint8_t> bytes;
  cv::imencode(".png", mm, bytes);
  png.data.assign(12, 0);  // compressed_depth_image_transport's configuration header
  png.data.insert(png.data.end(), bytes.begin(), bytes.end());
  cv::Mat depth;
  ASSERT_EQ(convert::compressedDepthToMetres(png, depth), "");
  EXPECT_FLOAT_EQ(depth.at<float>(1, 1), 1.234f);

  sensor_msgs::CompressedImage garbage;
  garbage.data.assign(100, 7);
  EXPECT_NE(convert::compressedColourToBgr(garbage, bgr), "");
  EXPECT_NE(convert::compressedDepthToMetres(garbage, depth), "");
  EXPECT_NE(convert::compressedDepthToMetres(jpeg, depth), "");
}

TEST(Conversions, CameraInfo) {
  sensor_msgs::CameraInfo info;
  info.width = 640;
  info.height = 480;
  info.distortion_model = "plumb_bob";
  info.D = {0.1, -0.2, 0.001, 0.002, 0.3};
  info.K = {500.0, 0.0, 320.0, 0.0, 501.0, 240.0, 0.0, 0.0, 1.0};
  CameraModel camera;
  ASSERT_EQ(convert::cameraInfoToModel(info, camera), "");
  EXPECT_DOUBLE_EQ(camera.fy, 501.0);
  EXPECT_DOUBLE_EQ(camera.distortion[4], 0.3);
  info.K[0] = 0.0;
  EXPECT_NE(convert::cameraInfoToModel(info, camera), "");
  EXPECT_DOUBLE_EQ(camera.fx, 500.0);  // untouched on error
}

TEST(Conversions, FeatureFrameRoundTrip) {
  FrameFeatures in;
  in.stamp = 12.5;
  in.camera.fx = 517.3;
  in.camera.fy = 516.5;
  in.camera.cx = 318.6;
  in.camera.cy = 255.3;
  in.camera.distortion = {{0.26, -0.95, -0.005, 0.002, 1.16}};
  in.features.keypoints = {cv::KeyPoint(10.5f, 20.25f, 31.0f, 45.0f, 0.01f, 2), cv::KeyPoint(1, 2, 3, 4, 5, 0)};
  in.features.points = {{0.1f, 0.2f, 1.0f}, {-0.5f, 0.0f, 2.5f}};
  in.features.descriptors = cv::Mat(2, 32, CV_8UC1);
  for (int i = 0; i < 64; ++i) in.features.descriptors.data[i] = static_cast<uint8_t>(i * 3);
  in.features.detected = 7;
  in.stage_ms[kStageFeatures] = 4.5;
  in.mask_fraction = 0.8;
  in.clahe_applied = true;

  kinect_vo_msgs::FeatureFrame msg;
  convert::toMsg(in, msg);
  msg.header.stamp = ros::Time(in.stamp);
  EXPECT_EQ(msg.descriptor_rows, 2u);
  EXPECT_EQ(msg.descriptor_cols, 32u);

  FrameFeatures out;
  ASSERT_EQ(convert::fromMsg(msg, out), "");
  EXPECT_DOUBLE_EQ(out.stamp, 12.5);
  EXPECT_DOUBLE_EQ(out.camera.cx, 318.6);
  EXPECT_DOUBLE_EQ(out.camera.distortion[4], 1.16);
  ASSERT_EQ(out.features.size(), 2u);
  EXPECT_EQ(out.features.keypoints[0].octave, 2);
  EXPECT_FLOAT_EQ(out.features.keypoints[0].pt.y, 20.25f);
  EXPECT_TRUE(out.features.points[1].isApprox(in.features.points[1]));
  EXPECT_EQ(cv::norm(out.features.descriptors, in.features.descriptors, cv::NORM_INF), 0.0);
  EXPECT_EQ(out.features.detected, 7);
  EXPECT_DOUBLE_EQ(out.stage_ms[kStageFeatures], 4.5);
  EXPECT_TRUE(out.clahe_applied);

  msg.points.pop_back();
  EXPECT_NE(convert::fromMsg(msg, out).find("inconsistent"), std::string::npos);
}

TEST(Conversions, OrganisedCloud) {
  cv::Mat cloud(2, 3, CV_32FC3, cv::Scalar(1, 2, 3));
  cloud.at<cv::Vec3f>(1, 2) = cv::Vec3f(NAN, NAN, NAN);
  sensor_msgs::PointCloud2 msg;
  convert::cloudToMsg(cloud, msg);
  EXPECT_EQ(msg.width, 3u);
  EXPECT_EQ(msg.height, 2u);
  EXPECT_FALSE(msg.is_dense);
  ASSERT_EQ(msg.data.size(), 72u);
  float last[3];
  std::memcpy(last, &msg.data[60], 12);
  EXPECT_TRUE(std::isnan(last[0]));
  float first[3];
  std::memcpy(first, &msg.data[0], 12);
  EXPECT_FLOAT_EQ(first[2], 3.0f);
}

TEST(Conversions, CloudFieldsAreWhatPointCloud2ReadersExpect) {
  cv::Mat cloud(4, 5, CV_32FC3);
  cv::randu(cloud, cv::Scalar::all(-3.0), cv::Scalar::all(3.0));
  cloud.at<cv::Vec3f>(3, 4) = cv::Vec3f(NAN, NAN, NAN);
  sensor_msgs::PointCloud2 msg;
  convert::cloudToMsg(cloud, msg);
  ASSERT_EQ(msg.fields.size(), 3u);
  EXPECT_EQ(msg.point_step, 12u);
  EXPECT_EQ(msg.row_step, 60u);
  EXPECT_FALSE(msg.is_bigendian);
  // Read back with the field's own iterators, by name: every value bit for bit, in image order.
  sensor_msgs::PointCloud2ConstIterator<float> x(msg, "x"), y(msg, "y"), z(msg, "z");
  for (int r = 0; r < cloud.rows; ++r)
    for (int c = 0; c < cloud.cols; ++c, ++x, ++y, ++z) {
      const cv::Vec3f p = cloud.at<cv::Vec3f>(r, c);
      EXPECT_EQ(std::memcmp(&*x, &p[0], 4), 0);
      EXPECT_EQ(std::memcmp(&*y, &p[1], 4), 0);
      EXPECT_EQ(std::memcmp(&*z, &p[2], 4), 0);
    }
  EXPECT_FALSE(x != x.end());  // every point read, none left over

  // Not a CV_32FC3 cloud: an empty message, never stale data of an earlier one.
  convert::cloudToMsg(cv::Mat(4, 5, CV_32FC1, cv::Scalar(1.0f)), msg);
  EXPECT_EQ(msg.width * msg.height, 0u);
  EXPECT_TRUE(msg.data.empty());
  convert::cloudToMsg(cv::Mat(), msg);
  EXPECT_TRUE(msg.data.empty());
}

TEST(Conversions, CameraModelRoundTrip) {
  CameraModel camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 517.306408;
  camera.fy = 516.469215;
  camera.cx = 318.643040;
  camera.cy = 255.313989;
  camera.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
  sensor_msgs::CameraInfo info;
  info.header.frame_id = "kept";
  convert::modelToCameraInfo(camera, info);
  EXPECT_EQ(info.header.frame_id, "kept");  // the header is the caller's
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  EXPECT_EQ(info.P[0], camera.fx);
  EXPECT_EQ(info.P[3], 0.0);  // a monocular camera: no baseline
  EXPECT_EQ(info.R[0] + info.R[4] + info.R[8], 3.0);
  CameraModel back;
  ASSERT_EQ(convert::cameraInfoToModel(info, back), "");
  EXPECT_EQ(back.width, camera.width);
  EXPECT_EQ(back.height, camera.height);
  EXPECT_EQ(back.fx, camera.fx);
  EXPECT_EQ(back.fy, camera.fy);
  EXPECT_EQ(back.cx, camera.cx);
  EXPECT_EQ(back.cy, camera.cy);
  EXPECT_EQ(back.distortion, camera.distortion);

  // An invalid model makes a CameraInfo the reader refuses, not one that looks fine.
  CameraModel bad = camera;
  bad.fx = 0.0;
  convert::modelToCameraInfo(bad, info);
  EXPECT_NE(convert::cameraInfoToModel(info, back), "");
}

TEST(Conversions, MetresTo32FC1IsLossless) {
  // TUM depth: raw / 5000, the floats TumDataset produces; 0 = no measurement.
  cv::Mat depth(3, 4, CV_32FC1);
  for (int i = 0; i < 12; ++i) depth.at<float>(i / 4, i % 4) = static_cast<float>(1000 + 3717 * i) / 5000.0f;
  depth.at<float>(0, 1) = 0.0f;
  depth.at<float>(1, 1) = -1.0f;
  depth.at<float>(2, 1) = std::numeric_limits<float>::infinity();
  depth.at<float>(2, 2) = std::nextafter(1.0f, 2.0f);  // one ulp: must survive
  sensor_msgs::Image msg;
  ASSERT_EQ(convert::metresToDepthImage(depth, enc::TYPE_32FC1, msg), "");
  EXPECT_EQ(msg.encoding, enc::TYPE_32FC1);
  EXPECT_EQ(msg.step, 16u);
  float raw[12];
  std::memcpy(raw, msg.data.data(), sizeof(raw));
  EXPECT_TRUE(std::isnan(raw[1]));  // REP-118: NaN, no measurement
  EXPECT_TRUE(std::isnan(raw[5]));
  EXPECT_TRUE(std::isnan(raw[9]));
  cv::Mat back;
  ASSERT_EQ(convert::depthToMetres(msg, back), "");
  ASSERT_EQ(back.type(), CV_32FC1);
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) {
      const float expected = c == 1 ? 0.0f : depth.at<float>(r, c);
      EXPECT_EQ(std::memcmp(&back.at<float>(r, c), &expected, 4), 0) << r << "," << c;
    }
}

TEST(Conversions, MetresTo16UC1RoundsToMillimetres) {
  cv::Mat depth(1, 6, CV_32FC1);
  const float values[6] = {1.2344f, 1.2346f, 0.0f, NAN, 65.535f, 70.0f};
  for (int c = 0; c < 6; ++c) depth.at<float>(0, c) = values[c];
  sensor_msgs::Image msg;
  ASSERT_EQ(convert::metresToDepthImage(depth, enc::TYPE_16UC1, msg), "");
  EXPECT_EQ(msg.encoding, enc::TYPE_16UC1);
  uint16_t mm[6];
  std::memcpy(mm, msg.data.data(), sizeof(mm));
  EXPECT_EQ(mm[0], 1234);
  EXPECT_EQ(mm[1], 1235);
  EXPECT_EQ(mm[2], 0);
  EXPECT_EQ(mm[3], 0);
  EXPECT_EQ(mm[4], 65535);
  EXPECT_EQ(mm[5], 0);  // beyond 16 bits: no measurement, not a wrong distance
  cv::Mat back;
  ASSERT_EQ(convert::depthToMetres(msg, back), "");
  EXPECT_NEAR(back.at<float>(0, 0), 1.2344f, 0.0005f);
  EXPECT_EQ(back.at<float>(0, 5), 0.0f);
}

TEST(Conversions, BgrToImageRoundTrip) {
  cv::Mat bgr(3, 5, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(256));
  for (const std::string& encoding : {enc::BGR8, enc::RGB8}) {
    sensor_msgs::Image msg;
    ASSERT_EQ(convert::bgrToImage(bgr, encoding, msg), "") << encoding;
    EXPECT_EQ(msg.encoding, encoding);
    EXPECT_EQ(msg.step, 15u);
    EXPECT_EQ(msg.data[0], encoding == enc::BGR8 ? bgr.at<cv::Vec3b>(0, 0)[0] : bgr.at<cv::Vec3b>(0, 0)[2]);
    cv::Mat back;
    ASSERT_EQ(convert::colourToBgr(msg, back), "") << encoding;
    EXPECT_EQ(cv::norm(back, bgr, cv::NORM_INF), 0.0) << encoding;
  }
  // A view into a larger image (not continuous) is written row by row.
  cv::Mat big(6, 8, CV_8UC3);
  cv::randu(big, cv::Scalar::all(0), cv::Scalar::all(256));
  const cv::Mat view = big(cv::Rect(1, 2, 5, 3));
  sensor_msgs::Image msg;
  ASSERT_EQ(convert::bgrToImage(view, enc::BGR8, msg), "");
  cv::Mat back;
  ASSERT_EQ(convert::colourToBgr(msg, back), "");
  EXPECT_EQ(cv::norm(back, view, cv::NORM_INF), 0.0);
}

TEST(Conversions, ImagesFromBadMatricesAreRefused) {
  sensor_msgs::Image msg;
  msg.encoding = "untouched";
  EXPECT_NE(convert::metresToDepthImage(cv::Mat(), enc::TYPE_32FC1, msg), "");
  EXPECT_NE(convert::metresToDepthImage(cv::Mat(2, 2, CV_16UC1), enc::TYPE_16UC1, msg), "");  // not metres
  EXPECT_NE(convert::metresToDepthImage(cv::Mat(2, 2, CV_32FC1, cv::Scalar(1.0f)), "mono16", msg), "");
  EXPECT_NE(convert::bgrToImage(cv::Mat(), enc::BGR8, msg), "");
  EXPECT_NE(convert::bgrToImage(cv::Mat(2, 2, CV_8UC1), enc::BGR8, msg), "");
  EXPECT_NE(convert::bgrToImage(cv::Mat(2, 2, CV_8UC4), enc::BGR8, msg), "");
  EXPECT_NE(convert::bgrToImage(cv::Mat(2, 2, CV_8UC3), enc::MONO8, msg), "");
  EXPECT_EQ(msg.encoding, "untouched");
  EXPECT_TRUE(msg.data.empty());
}

TEST(Conversions, BaseOdometryIsPlanar) {
  BaseOdometry base;
  base.x = 1.5;
  base.y = -0.25;
  base.theta = 3.0;
  nav_msgs::Odometry msg;
  msg.child_frame_id = "kept";
  msg.pose.covariance[1] = 7.0;  // stale values of a reused message go
  convert::baseOdometryToMsg(base, msg);
  EXPECT_EQ(msg.child_frame_id, "kept");
  Eigen::Isometry3d pose;
  ASSERT_EQ(convert::fromMsg(msg.pose.pose, pose), "");
  EXPECT_NEAR(pose.translation().x(), 1.5, 1e-12);
  EXPECT_NEAR(pose.translation().y(), -0.25, 1e-12);
  EXPECT_EQ(pose.translation().z(), 0.0);
  EXPECT_NEAR(std::atan2(pose.linear()(1, 0), pose.linear()(0, 0)), 3.0, 1e-12);
  EXPECT_NEAR(pose.linear()(2, 2), 1.0, 1e-12);  // no roll, no pitch
  EXPECT_EQ(msg.pose.covariance[1], 0.0);
  EXPECT_GT(msg.pose.covariance[0], msg.pose.covariance[14]);  // x less certain than z
}

TEST(Conversions, PoseRefusesNonFinite) {
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = NAN;
  geometry_msgs::Pose pose;
  pose.position.x = 1.0;
  EXPECT_FALSE(convert::toMsg(bad, pose));
  EXPECT_DOUBLE_EQ(pose.position.x, 1.0);
}

// Before: a 16UC1 image whose step is not a multiple of 2 made cv::Mat throw in a front-end worker thread,
// which ended the whole manager. Now it is refused with the reason (and a padded even step still works).
TEST(Conversions, DepthStepThatIsNoMultipleOfThePixelIsRefused) {
  sensor_msgs::Image odd = image(enc::TYPE_16UC1, 4, 2, 2);
  odd.step = 9;
  odd.data.assign(18, 0);
  cv::Mat depth;
  const std::string error = convert::depthToMetres(odd, depth);
  EXPECT_NE(error.find("not a multiple of the 2-byte pixel"), std::string::npos) << error;
  // 8-bit colour rows may be padded to any byte count (OpenCV needs whole channel elements only).
  sensor_msgs::Image colour = image(enc::RGBA8, 3, 2, 4);
  colour.step = 14;
  colour.data.assign(28, 0);
  colour.data[14] = 200, colour.data[16] = 50;  // row 1, column 0: R 200, B 50
  cv::Mat bgr;
  ASSERT_EQ(convert::colourToBgr(colour, bgr), "");
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 0), cv::Vec3b(50, 0, 200));
  colour.step = 11;  // shorter than a row of 3 x 4 bytes
  EXPECT_NE(convert::colourToBgr(colour, bgr), "");

  sensor_msgs::Image padded = image(enc::TYPE_16UC1, 4, 2, 2);
  padded.step = 10;
  padded.data.assign(20, 0);
  padded.data[10] = 0xE8, padded.data[11] = 0x03;  // row 1, column 0: 1000 mm
  ASSERT_EQ(convert::depthToMetres(padded, depth), "");
  EXPECT_FLOAT_EQ(depth.at<float>(1, 0), 1.0f);
}

TEST(Conversions, SizesThatOverflowAreRefused) {
  sensor_msgs::Image huge = image(enc::BGR8, 1, 1, 3);
  huge.width = 0xFFFFFFFFu;
  huge.height = 3;
  huge.step = 0xFFFFFFFFu;
  cv::Mat out;
  EXPECT_NE(convert::colourToBgr(huge, out).find("exceeds"), std::string::npos);
  sensor_msgs::Image wraps = image(enc::TYPE_32FC1, 1, 1, 4);
  wraps.width = 0x40000000u;  // x 4 bytes wraps 32 bits to 0
  wraps.height = 1;
  wraps.step = 0;
  EXPECT_NE(convert::depthToMetres(wraps, out), "");

  // A PNG header that promises 100000 x 100000 px is refused before decoding allocates for it.
  const cv::Mat small(4, 4, CV_16UC1, cv::Scalar(1000));
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", small, png));
  for (int i = 0; i < 2; ++i) {
    const uint32_t v = 100000;
    const uint8_t be[4] = {static_cast<uint8_t>(v >> 24), static_cast<uint8_t>(v >> 16), static_cast<uint8_t>(v >> 8),
                           static_cast<uint8_t>(v)};
    std::memcpy(&png[16 + 4 * i], be, 4);
  }
  sensor_msgs::CompressedImage compressed;
  compressed.format = "16UC1; compressedDepth png";
  compressed.data = png;
  EXPECT_NE(convert::compressedDepthToMetres(compressed, out).find("promises"), std::string::npos);
}

TEST(Conversions, CameraInfoWithAbsurdValuesIsRefused) {
  sensor_msgs::CameraInfo good;
  good.width = 640;
  good.height = 480;
  good.K = {525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0};
  CameraModel camera;
  ASSERT_EQ(convert::cameraInfoToModel(good, camera), "");
  auto refused = [&](sensor_msgs::CameraInfo info) { return !convert::cameraInfoToModel(info, camera).empty(); };
  sensor_msgs::CameraInfo bad = good;
  bad.K[0] = 1e12;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.K[4] = NAN;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.K[8] = 0.0;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.width = 0;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.height = 1u << 31;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.K[2] = 1e7;
  EXPECT_TRUE(refused(bad));
  bad = good;
  bad.distortion_model = "plumb_bob";
  bad.D = {INFINITY, 0, 0, 0, 0};
  EXPECT_TRUE(refused(bad));
}

namespace {

kinect_vo_msgs::FeatureFrame goodFrame() {
  kinect_vo_msgs::FeatureFrame msg;
  msg.width = 640;
  msg.height = 480;
  msg.fx = msg.fy = 525.0;
  msg.cx = 319.5;
  msg.cy = 239.5;
  msg.keypoints.resize(2);
  msg.points.resize(2);
  for (int i = 0; i < 2; ++i) {
    msg.keypoints[i].x = 100.0f + i;
    msg.keypoints[i].y = 50.0f;
    msg.points[i].z = 1.5f;
  }
  msg.descriptor_rows = 2;
  msg.descriptor_cols = 32;
  msg.descriptors.assign(64, 0x5a);
  return msg;
}

}  // namespace

// Before: a point with z = 0 reached the estimator and became an infinite pixel cast to int in the guided matcher.
TEST(Conversions, FeatureFrameWithZeroDepthOrGarbageIsRefused) {
  FrameFeatures out;
  ASSERT_EQ(convert::fromMsg(goodFrame(), out), "");
  kinect_vo_msgs::FeatureFrame bad = goodFrame();
  bad.points[1].z = 0.0f;
  EXPECT_NE(convert::fromMsg(bad, out).find("depth z = 0"), std::string::npos) << convert::fromMsg(bad, out);
  bad = goodFrame();
  bad.points[0].z = -1.0f;
  EXPECT_NE(convert::fromMsg(bad, out), "");
  bad = goodFrame();
  bad.keypoints[0].x = NAN;
  EXPECT_NE(convert::fromMsg(bad, out).find("not finite"), std::string::npos);
  bad = goodFrame();
  bad.keypoints[1].octave = -5;
  EXPECT_NE(convert::fromMsg(bad, out).find("octave"), std::string::npos);
  bad = goodFrame();
  bad.fx = 0.0;
  EXPECT_NE(convert::fromMsg(bad, out).find("camera"), std::string::npos);
  bad = goodFrame();
  bad.width = 0;
  EXPECT_NE(convert::fromMsg(bad, out), "");
  bad = goodFrame();
  bad.descriptor_rows = 0x80000000u;  // rows x cols overflows 32 bits to 0 (with cols 2)
  bad.descriptor_cols = 2;
  bad.descriptors.clear();
  EXPECT_NE(convert::fromMsg(bad, out), "");
}

TEST(Conversions, PosesAndTransformsFromOutsideAreChecked) {
  geometry_msgs::Pose pose;
  pose.orientation.w = 1.0;
  pose.position.x = 2.0;
  Eigen::Isometry3d t;
  ASSERT_EQ(convert::fromMsg(pose, t), "");
  EXPECT_DOUBLE_EQ(t.translation().x(), 2.0);
  pose.orientation.w = 1.004;  // float rounding in a publisher: normalised
  ASSERT_EQ(convert::fromMsg(pose, t), "");
  EXPECT_NEAR(Eigen::Quaterniond(t.linear()).norm(), 1.0, 1e-12);

  const Eigen::Isometry3d untouched = t;
  geometry_msgs::Pose bad = pose;
  bad.orientation.w = 2.0;  // far from unit length
  EXPECT_NE(convert::fromMsg(bad, t).find("length"), std::string::npos);
  bad.orientation.w = 0.0;  // all zero
  EXPECT_NE(convert::fromMsg(bad, t), "");
  bad = pose;
  bad.position.y = NAN;
  EXPECT_NE(convert::fromMsg(bad, t).find("not finite"), std::string::npos);
  bad = pose;
  bad.position.z = 1e9;
  EXPECT_NE(convert::fromMsg(bad, t), "");
  EXPECT_TRUE(t.isApprox(untouched));

  // The camera mount from TF goes through the same checks.
  geometry_msgs::Transform mount;
  mount.translation.z = 0.3;
  mount.rotation.x = mount.rotation.y = mount.rotation.z = mount.rotation.w = 0.5;
  ASSERT_EQ(convert::fromMsg(mount, t), "");
  mount.rotation.w = INFINITY;
  EXPECT_NE(convert::fromMsg(mount, t).find("transform"), std::string::npos);
  mount.rotation.w = 0.5;
  mount.rotation.x = 5.0;
  EXPECT_NE(convert::fromMsg(mount, t), "");
}

TEST(Conversions, RejectedFrameWithoutCameraKeepsItsReason) {
  kinect_vo_msgs::FeatureFrame rejected;  // what the front-end publishes for a frame it could not use
  rejected.problem = "no camera_info received yet";
  rejected.rejected = true;
  FrameFeatures out;
  ASSERT_EQ(convert::fromMsg(rejected, out), "");
  EXPECT_EQ(out.problem, "no camera_info received yet");
  EXPECT_TRUE(out.rejected);
}

// ---- Camera drivers and viewer images (the Kinect driver nodelet, the front-end's features image) ------------

TEST(Conversions, PackedBufferBecomesTheImageWithoutACopy) {
  std::vector<uint8_t> depth(640 * 480 * 2, 7);
  const uint8_t* buffer = depth.data();
  sensor_msgs::Image out;
  ASSERT_EQ(convert::packedToImage(std::move(depth), 640, 480, enc::TYPE_16UC1, out), "");
  EXPECT_EQ(out.data.data(), buffer);  // moved, not copied
  EXPECT_EQ(out.step, 1280u);
  EXPECT_EQ(out.width, 640u);
  EXPECT_EQ(out.height, 480u);
  EXPECT_EQ(out.encoding, enc::TYPE_16UC1);
  EXPECT_EQ(out.is_bigendian, 0);
  cv::Mat metres;
  ASSERT_EQ(convert::depthToMetres(out, metres), "");  // what a subscriber in the manager reads
  EXPECT_FLOAT_EQ(metres.at<float>(0, 0), (7 + 7 * 256) / 1000.0f);

  std::vector<uint8_t> colour(4 * 2 * 3, 1);
  ASSERT_EQ(convert::packedToImage(std::move(colour), 4, 2, enc::RGB8, out), "");
  EXPECT_EQ(out.step, 12u);

  const sensor_msgs::Image before = out;
  std::vector<uint8_t> short_buffer(4 * 2 * 3 - 1, 0);
  EXPECT_NE(convert::packedToImage(std::move(short_buffer), 4, 2, enc::RGB8, out).find("bytes"), std::string::npos);
  EXPECT_EQ(short_buffer.size(), 4u * 2 * 3 - 1);  // refused: not moved from
  std::vector<uint8_t> any(24, 0);
  EXPECT_NE(convert::packedToImage(std::move(any), 4, 2, "yuv422", out).find("not supported"), std::string::npos);
  EXPECT_NE(convert::packedToImage(std::move(any), 0, 2, enc::RGB8, out), "");
  EXPECT_NE(convert::packedToImage(std::move(any), 20000, 2, enc::MONO8, out), "");
  EXPECT_EQ(any.size(), 24u);
  EXPECT_EQ(out.data, before.data);
  EXPECT_EQ(out.width, before.width);
}

TEST(Conversions, CameraModelToInfoAndBackIsTheSameCamera) {
  CameraModel camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 525.0;
  camera.fy = 524.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.distortion = {{0.1, -0.2, 0.001, 0.002, 0.03}};
  sensor_msgs::CameraInfo info;
  info.binning_x = 2;  // stale values are overwritten
  convert::modelToCameraInfo(camera, info);
  EXPECT_EQ(info.width, 640u);
  EXPECT_EQ(info.height, 480u);
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  ASSERT_EQ(info.D.size(), 5u);
  EXPECT_DOUBLE_EQ(info.K[0], 525.0);
  EXPECT_DOUBLE_EQ(info.K[2], 319.5);
  EXPECT_DOUBLE_EQ(info.K[4], 524.0);
  EXPECT_DOUBLE_EQ(info.K[5], 239.5);
  EXPECT_DOUBLE_EQ(info.K[8], 1.0);
  EXPECT_DOUBLE_EQ(info.R[0] + info.R[4] + info.R[8], 3.0);
  EXPECT_DOUBLE_EQ(info.P[0], 525.0);
  EXPECT_DOUBLE_EQ(info.P[6], 239.5);
  EXPECT_DOUBLE_EQ(info.P[3], 0.0);  // no baseline: a single camera
  EXPECT_DOUBLE_EQ(info.P[10], 1.0);
  EXPECT_EQ(info.binning_x, 0u);

  CameraModel back;
  ASSERT_EQ(convert::cameraInfoToModel(info, back), "");
  EXPECT_EQ(back.width, camera.width);
  EXPECT_EQ(back.height, camera.height);
  EXPECT_DOUBLE_EQ(back.fx, camera.fx);
  EXPECT_DOUBLE_EQ(back.fy, camera.fy);
  EXPECT_DOUBLE_EQ(back.cx, camera.cx);
  EXPECT_DOUBLE_EQ(back.cy, camera.cy);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(back.distortion[i], camera.distortion[i]);

  CameraModel zero;  // a camera without intrinsics goes out as it is, and the receiver refuses it
  convert::modelToCameraInfo(zero, info);
  EXPECT_DOUBLE_EQ(info.K[0], 0.0);
  EXPECT_NE(convert::cameraInfoToModel(info, back), "");
}

TEST(Conversions, FeaturesImageIsACopyWithTheKeypointsDrawn) {
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(cv::Point2f(20.f, 20.f), 28.f)};  // radius 7 px
  sensor_msgs::Image out;
  ASSERT_EQ(convert::featuresImageToMsg(bgr, keypoints, out), "");
  EXPECT_EQ(out.encoding, enc::BGR8);
  EXPECT_EQ(out.width, 64u);
  EXPECT_EQ(out.height, 48u);
  EXPECT_EQ(out.step, 64u * 3);
  ASSERT_EQ(out.data.size(), 64u * 48 * 3);
  auto pixel = [&](int x, int y) {
    const uint8_t* p = &out.data[static_cast<std::size_t>(y) * out.step + 3 * x];
    return cv::Vec3b(p[0], p[1], p[2]);
  };
  EXPECT_EQ(pixel(0, 0), cv::Vec3b(10, 20, 30));    // far from the feature: the colour image
  EXPECT_EQ(pixel(20, 20), cv::Vec3b(10, 20, 30));  // the circle's centre stays clear
  EXPECT_GT(pixel(27, 20)[1], 200);                 // on the circle: green
  EXPECT_LT(pixel(27, 20)[2], 30);
  EXPECT_GT(pixel(20, 13)[1], 200);
  EXPECT_EQ(bgr.at<cv::Vec3b>(20, 27), cv::Vec3b(10, 20, 30));  // the input is not drawn on

  ASSERT_EQ(convert::featuresImageToMsg(bgr, {}, out), "");  // no features: the plain colour image
  EXPECT_EQ(pixel(27, 20), cv::Vec3b(10, 20, 30));
  EXPECT_NE(convert::featuresImageToMsg(cv::Mat(), keypoints, out), "");
  EXPECT_NE(convert::featuresImageToMsg(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), keypoints, out), "");
}

namespace {

BackendSnapshot threeKeyframes() {
  BackendSnapshot s;
  s.revision = 5;
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d raw = Eigen::Isometry3d::Identity();
    raw.translation() = Eigen::Vector3d(i, 0.5 * i, 0.0);
    Eigen::Isometry3d corrected = raw;
    corrected.translation().y() -= 0.01 * i;
    s.ids.push_back(10 + i);
    s.stamps.push_back(100.0 + i);
    s.raw.push_back(raw);
    s.corrected.push_back(corrected);
  }
  s.loops = {{10, 12}};
  s.correction.translation() = Eigen::Vector3d(0.0, -0.02, 0.0);
  return s;
}

}  // namespace

TEST(Conversions, BackendStatusFillsTheStatusFields) {
  BackendStatus in;
  in.keyframes = 12;
  in.loops_found = 4;
  in.loops_accepted = 3;
  in.loops_rejected = 1;
  in.revision = 7;
  in.last_query_ms = 1.5;
  in.last_optimise_ms = 20.25;
  kinect_vo_msgs::VoStatus out;
  convert::toMsg(in, out);
  EXPECT_EQ(out.backend_keyframes, 12u);
  EXPECT_EQ(out.loops_found, 4u);
  EXPECT_EQ(out.loops_accepted, 3u);
  EXPECT_EQ(out.loops_rejected, 1u);
  EXPECT_EQ(out.graph_revision, 7u);
  EXPECT_FLOAT_EQ(out.loop_query_ms, 1.5f);
  EXPECT_FLOAT_EQ(out.optimise_ms, 20.25f);
  in.keyframes = static_cast<std::size_t>(std::numeric_limits<uint32_t>::max()) + 5;
  convert::toMsg(in, out);
  EXPECT_EQ(out.backend_keyframes, std::numeric_limits<uint32_t>::max());  // saturates, never wraps
}

TEST(Conversions, SnapshotBecomesTheKeyframeGraph) {
  const BackendSnapshot s = threeKeyframes();
  kinect_vo_msgs::KeyframeGraph g;
  ASSERT_EQ(convert::toMsg(s, g), "");
  EXPECT_EQ(g.revision, 5u);
  EXPECT_EQ(g.ids, (std::vector<int64_t>{10, 11, 12}));
  EXPECT_EQ(g.stamps, (std::vector<double>{100.0, 101.0, 102.0}));
  ASSERT_EQ(g.poses.size(), 3u);
  EXPECT_DOUBLE_EQ(g.poses[2].position.x, 2.0);
  EXPECT_DOUBLE_EQ(g.poses[2].position.y, 0.98);  // the corrected pose, not the raw one
  EXPECT_DOUBLE_EQ(g.poses[2].orientation.w, 1.0);
  EXPECT_DOUBLE_EQ(g.correction.position.y, -0.02);
  EXPECT_EQ(g.loop_from, (std::vector<int64_t>{10}));
  EXPECT_EQ(g.loop_to, (std::vector<int64_t>{12}));
}

TEST(Conversions, BrokenSnapshotsAreRefusedAndLeaveTheMessage) {
  kinect_vo_msgs::KeyframeGraph g;
  g.revision = 99;
  BackendSnapshot nan = threeKeyframes();
  nan.corrected[1].translation().z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(convert::toMsg(nan, g).find("non-finite"), std::string::npos);
  BackendSnapshot short_stamps = threeKeyframes();
  short_stamps.stamps.pop_back();
  EXPECT_NE(convert::toMsg(short_stamps, g), "");
  BackendSnapshot unsorted = threeKeyframes();
  std::swap(unsorted.ids[0], unsorted.ids[1]);
  EXPECT_NE(convert::toMsg(unsorted, g).find("ascend"), std::string::npos);
  BackendSnapshot stray_loop = threeKeyframes();
  stray_loop.loops.push_back({11, 42});
  EXPECT_NE(convert::toMsg(stray_loop, g).find("42"), std::string::npos);
  BackendSnapshot bad_correction = threeKeyframes();
  bad_correction.correction.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_NE(convert::toMsg(bad_correction, g), "");
  EXPECT_EQ(g.revision, 99u);
  EXPECT_TRUE(g.ids.empty());
}

TEST(Conversions, LoopMarkersShowKeyframesAndAcceptedLoops) {
  std_msgs::Header header;
  header.frame_id = "map";
  BackendSnapshot s = threeKeyframes();
  visualization_msgs::MarkerArray markers;
  convert::loopMarkersToMsg(s, header, markers);
  ASSERT_EQ(markers.markers.size(), 2u);
  const visualization_msgs::Marker& keyframes = markers.markers[0];
  const visualization_msgs::Marker& loops = markers.markers[1];
  EXPECT_EQ(keyframes.type, visualization_msgs::Marker::SPHERE_LIST);
  EXPECT_EQ(keyframes.header.frame_id, "map");
  ASSERT_EQ(keyframes.points.size(), 3u);
  EXPECT_DOUBLE_EQ(keyframes.points[1].y, 0.49);
  EXPECT_EQ(loops.type, visualization_msgs::Marker::LINE_LIST);
  EXPECT_EQ(loops.action, visualization_msgs::Marker::ADD);
  ASSERT_EQ(loops.points.size(), 2u);
  EXPECT_DOUBLE_EQ(loops.points[0].x, 0.0);
  EXPECT_DOUBLE_EQ(loops.points[1].x, 2.0);
  EXPECT_DOUBLE_EQ(loops.pose.orientation.w, 1.0);

  // A keyframe without a finite pose is left out, and so is the loop that reaches it.
  s.corrected[2].translation().x() = std::numeric_limits<double>::quiet_NaN();
  convert::loopMarkersToMsg(s, header, markers);
  EXPECT_EQ(markers.markers[0].points.size(), 2u);
  EXPECT_EQ(markers.markers[1].action, visualization_msgs::Marker::DELETE);
  for (const auto& m : markers.markers)
    for (const auto& p : m.points) EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));

  convert::loopMarkersToMsg(BackendSnapshot(), header, markers);  // after a reset: rviz drops both
  ASSERT_EQ(markers.markers.size(), 2u);
  EXPECT_EQ(markers.markers[0].action, visualization_msgs::Marker::DELETE);
  EXPECT_EQ(markers.markers[1].action, visualization_msgs::Marker::DELETE);
}
