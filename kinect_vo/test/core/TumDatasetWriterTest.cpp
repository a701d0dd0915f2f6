// The recording format (TumDatasetWriter, formatDatasetInfo) and the base pose per frame (baseOdometryAt):
// files, index lines, 16-bit depth, colour order, dataset.yaml keys, and a write -> read round trip through
// the module's own readers.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "kinect_vo/tum_dataset.h"

using namespace kinect_vo;
namespace fs = std::filesystem;

namespace {

fs::path freshDirectory(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("kinect_vo_tum_writer_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::vector<std::string> dataLines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  return lines;
}

std::string slurp(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

CameraModel testCamera() {
  CameraModel camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = 525.0;
  camera.fy = 525.5;
  camera.cx = 3.5;
  camera.cy = 2.5;
  camera.distortion = {0.1, -0.2, 0.001, 0.002, 0.05};
  return camera;
}

BaseOdometry base(double x, double y, double theta) {
  BaseOdometry b;
  b.x = x;
  b.y = y;
  b.theta = theta;
  return b;
}

void expectSameInfo(const DatasetInfo& a, const DatasetInfo& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  // Exact: the writer's numbers read back to the same doubles.
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.fy, b.camera.fy);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.distortion, b.camera.distortion);
  EXPECT_EQ(a.depth.depth_scale, b.depth.depth_scale);
  EXPECT_EQ(a.depth.invalid_values, b.depth.invalid_values);
  EXPECT_EQ(a.depth_registered_to_rgb, b.depth_registered_to_rgb);
  EXPECT_EQ(a.groundtruth, b.groundtruth);
  EXPECT_EQ(a.has_depth_to_rgb, b.has_depth_to_rgb);
  if (!a.has_depth_to_rgb || !b.has_depth_to_rgb) return;  // the mapping's values mean nothing then
  EXPECT_EQ(a.depth_to_rgb.scale, b.depth_to_rgb.scale);
  EXPECT_EQ(a.depth_to_rgb.shift_u, b.depth_to_rgb.shift_u);
  EXPECT_EQ(a.depth_to_rgb.shift_v, b.depth_to_rgb.shift_v);
}

}  // namespace

TEST(TumDatasetWriter, WritesFramesIndexesOdometryAndYaml) {
  const fs::path dir = freshDirectory("frames");
  TumDatasetWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "living_room", error)) << error;
  writer.setCamera(testCamera(), true);

  const cv::Mat bgr(6, 8, CV_8UC3, cv::Scalar(30, 20, 10));  // B=30, G=20, R=10
  cv::Mat depth_mm(6, 8, CV_16UC1, cv::Scalar(4321));
  depth_mm.at<uint16_t>(0, 0) = 0;
  cv::Mat depth_m(6, 8, CV_32FC1, cv::Scalar(1.5f));
  depth_m.at<float>(1, 1) = std::nanf("");
  depth_m.at<float>(2, 2) = 70.0f;    // beyond 16-bit millimetres
  depth_m.at<float>(3, 4) = 65.535f;  // the largest, a hair above 65535 mm as a float
  ASSERT_TRUE(writer.addFrame(100.000001, bgr, 100.010002, depth_mm, base(1.25, -0.5, 0.3), error)) << error;
  ASSERT_TRUE(writer.addFrame(100.033, bgr, 100.040, depth_m, base(1.3, -0.5, 0.31), error)) << error;
  EXPECT_EQ(writer.frames(), 2);
  writer.close();

  const auto rgb_lines = dataLines(dir / "rgb.txt");
  ASSERT_EQ(rgb_lines.size(), 2u);
  EXPECT_EQ(rgb_lines[0], "100.000001 rgb/100.000001.png");
  const auto depth_lines = dataLines(dir / "depth.txt");
  ASSERT_EQ(depth_lines.size(), 2u);
  EXPECT_EQ(depth_lines[0], "100.010002 depth/100.010002.png");
  const auto assoc = dataLines(dir / "associations.txt");
  ASSERT_EQ(assoc.size(), 2u);
  EXPECT_EQ(assoc[0], "100.000001 rgb/100.000001.png 100.010002 depth/100.010002.png");
  const auto odom = dataLines(dir / "odometry.txt");
  ASSERT_EQ(odom.size(), 2u);
  EXPECT_EQ(odom[0], "100.000001 1.25 -0.5 0.3");

  const cv::Mat rgb_back = cv::imread((dir / "rgb/100.000001.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(rgb_back.type(), CV_8UC3);
  EXPECT_EQ(rgb_back.at<cv::Vec3b>(3, 3), cv::Vec3b(30, 20, 10));  // a true RGB PNG: red stays red
  const cv::Mat depth_back = cv::imread((dir / "depth/100.010002.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_back.type(), CV_16UC1);
  EXPECT_EQ(depth_back.at<uint16_t>(3, 3), 4321);
  EXPECT_EQ(depth_back.at<uint16_t>(0, 0), 0);
  const cv::Mat metres_back = cv::imread((dir / "depth/100.040000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(metres_back.type(), CV_16UC1);
  EXPECT_EQ(metres_back.at<uint16_t>(3, 3), 1500);
  EXPECT_EQ(metres_back.at<uint16_t>(1, 1), 0);  // NaN -> invalid
  EXPECT_EQ(metres_back.at<uint16_t>(2, 2), 0);  // out of range -> invalid
  EXPECT_EQ(metres_back.at<uint16_t>(3, 4), 65535);

  const std::string yaml = slurp(dir / "dataset.yaml");
  for (const char* key : {"name: \"living_room\"", "frames: 2", "width: 8", "height: 6", "fx: 525\n", "fy: 525.5",
                          "cx: 3.5", "cy: 2.5", "distortion: [0.1, -0.2, 0.001, 0.002, 0.05]", "depth_scale: 1000",
                          "depth_invalid: 0", "depth_registered_to_rgb: true"})
    EXPECT_NE(yaml.find(key), std::string::npos) << key << "\n" << yaml;
  fs::remove_all(dir);
}

// What the writer writes, the module's readers read back: dataset.yaml (every key), associations.txt with the
// images, odometry.txt.
TEST(TumDatasetWriter, WhatItWritesTumDatasetReadsBack) {
  const fs::path dir = freshDirectory("round_trip");
  TumDatasetWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "round trip", error)) << error;
  CameraModel camera = testCamera();
  camera.fx = 517.306408;
  camera.cx = 1.0 / 3.0;  // no short decimal form: needs all 17 digits
  writer.setCamera(camera, true);
  cv::Mat bgr(6, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat depth(6, 8, CV_16UC1, cv::Scalar(1234));
  const std::vector<BaseOdometry> bases{base(0.1, 0.2, -3.0), base(1e-7, -2.5, 3.14159)};
  for (int i = 0; i < 2; ++i) {
    bgr.at<cv::Vec3b>(0, 0)[0] = static_cast<uchar>(100 + i);
    ASSERT_TRUE(writer.addFrame(1305031910.765238 + i, bgr, 1305031910.771 + i, depth, bases[i], error)) << error;
  }
  writer.close();

  TumDataset dataset;
  ASSERT_EQ(dataset.open(dir.string()), "");
  EXPECT_EQ(dataset.skippedLines(), 0);
  DatasetInfo expected;
  expected.name = "round trip";
  expected.camera = camera;
  expected.depth.depth_scale = 1000.0;
  expected.depth.invalid_values = {0};
  expectSameInfo(dataset.info(), expected);
  ASSERT_EQ(dataset.size(), 2u);
  EXPECT_EQ(dataset.entries()[1].rgb_file, "rgb/1305031911.765238.png");
  EXPECT_NEAR(dataset.entries()[1].depth_stamp, 1305031911.771, 1e-6);
  for (std::size_t i = 0; i < 2; ++i) {
    RgbdFrame frame;
    ASSERT_EQ(dataset.load(i, frame), "");
    EXPECT_EQ(frame.bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(static_cast<uchar>(100 + i), 2, 3));
    EXPECT_FLOAT_EQ(frame.depth.at<float>(2, 2), 1.234f);
  }

  std::ifstream odometry_file(dir / "odometry.txt");
  std::vector<BaseOdometry> odometry;
  std::string problem;
  EXPECT_EQ(parseBaseOdometry(odometry_file, odometry, problem), 0) << problem;
  ASSERT_EQ(odometry.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(odometry[i].stamp, dataset.entries()[i].rgb_stamp, 1e-9);
    EXPECT_DOUBLE_EQ(odometry[i].x, bases[i].x);
    EXPECT_DOUBLE_EQ(odometry[i].y, bases[i].y);
    EXPECT_DOUBLE_EQ(odometry[i].theta, bases[i].theta);
  }
  fs::remove_all(dir);
}

// Every key of the schema, with values that have no short decimal form, an invalid-value list, unregistered
// depth with a mapping and a ground truth file.
TEST(TumDatasetWriter, FormatDatasetInfoParsesBackToTheSameInfo) {
  DatasetInfo info;
  info.name = "7scenes_redkitchen_a";
  info.camera.width = 640;
  info.camera.height = 480;
  info.camera.fx = 585.0 + 1e-9;
  info.camera.fy = 584.1234567890123;
  info.camera.cx = 320.0 / 3.0;
  info.camera.cy = 240.5;
  info.camera.distortion = {0.262383, -0.953104, -0.005358, 1e-12, 1.163314};
  info.depth.depth_scale = 5000.0;
  info.depth.invalid_values = {0, 65535};
  info.depth_registered_to_rgb = false;
  info.groundtruth = "truth/groundtruth.txt";
  info.has_depth_to_rgb = true;
  info.depth_to_rgb.scale = 1.0 / 1.07;
  info.depth_to_rgb.shift_u = -3.25;
  info.depth_to_rgb.shift_v = 0.1;
  const std::string text = formatDatasetInfo(info, 500);
  DatasetInfo back;
  ASSERT_EQ(parseDatasetInfo(text, "dataset.yaml", back), "") << text;
  expectSameInfo(back, info);
  EXPECT_NE(text.find("frames: 500\n"), std::string::npos) << text;

  // The optional keys stay out when unset, and a registered dataset says so.
  info.groundtruth.clear();
  info.has_depth_to_rgb = false;
  info.depth_registered_to_rgb = true;
  info.depth.invalid_values = {0};
  const std::string plain = formatDatasetInfo(info, 0);
  EXPECT_EQ(plain.find("groundtruth"), std::string::npos) << plain;
  EXPECT_EQ(plain.find("depth_to_rgb:"), std::string::npos) << plain;
  ASSERT_EQ(parseDatasetInfo(plain, "dataset.yaml", back), "") << plain;
  expectSameInfo(back, info);
}

// The same info and text as CPP_FORMATTED in kinect_vo/test/python/test_tum.py: the Python module's
// format_dataset_yaml writes what formatDatasetInfo writes.
TEST(TumDatasetWriter, FormatDatasetInfoMatchesThePythonWriter) {
  DatasetInfo info;
  info.name = "kitchen";
  info.camera.width = 640;
  info.camera.height = 480;
  info.camera.fx = 517.306408;
  info.camera.fy = 516.469215;
  info.camera.cx = 318.643040;
  info.camera.cy = 255.0;
  info.camera.distortion = {0.262383, -0.953104, 0.0, 0.002628, 1.163314};
  info.depth.depth_scale = 5000.0;
  info.depth.invalid_values = {0, 65535};
  info.depth_registered_to_rgb = false;
  info.has_depth_to_rgb = true;
  info.depth_to_rgb.scale = 0.95;
  info.depth_to_rgb.shift_u = -3.5;
  info.depth_to_rgb.shift_v = 2.0;
  info.groundtruth = "groundtruth.txt";
  EXPECT_EQ(formatDatasetInfo(info, 3),
            "name: \"kitchen\"\n"
            "frames: 3\n"
            "width: 640\n"
            "height: 480\n"
            "fx: 517.306408\n"
            "fy: 516.469215\n"
            "cx: 318.64304\n"
            "cy: 255\n"
            "distortion: [0.262383, -0.953104, 0, 0.002628, 1.163314]   # k1 k2 p1 p2 k3\n"
            "depth_scale: 5000   # depth PNG value / depth_scale = metres\n"
            "depth_invalid: [0, 65535]\n"
            "depth_registered_to_rgb: false\n"
            "depth_to_rgb: {scale: 0.95, shift_u: -3.5, shift_v: 2}\n"
            "groundtruth: \"groundtruth.txt\"\n");
}

TEST(TumDatasetWriter, RefusesToOverwriteADataset) {
  const fs::path dir = freshDirectory("overwrite");
  {
    TumDatasetWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(dir.string(), "first", error)) << error;
  }
  TumDatasetWriter again;
  std::string error;
  EXPECT_FALSE(again.open(dir.string(), "second", error));
  EXPECT_NE(error.find("already holds a dataset"), std::string::npos);
  fs::remove_all(dir);
}

TEST(TumDatasetWriter, RejectsWrongImagesStampsAndPoses) {
  const fs::path dir = freshDirectory("types");
  TumDatasetWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "types", error)) << error;
  const cv::Mat gray(4, 4, CV_8UC1, cv::Scalar(0));
  const cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(0));
  const cv::Mat depth8(4, 4, CV_8UC1, cv::Scalar(0));
  const cv::Mat depth(4, 4, CV_16UC1, cv::Scalar(1000));
  EXPECT_FALSE(writer.addFrame(1.0, gray, 1.0, depth, BaseOdometry(), error));
  EXPECT_FALSE(writer.addFrame(1.0, bgr, 1.0, depth8, BaseOdometry(), error));
  EXPECT_NE(error.find("16UC1"), std::string::npos);
  // What the readers would skip is not written: a negative or non-finite stamp, a non-finite pose.
  EXPECT_FALSE(writer.addFrame(-1.0, bgr, 1.0, depth, BaseOdometry(), error));
  EXPECT_NE(error.find("negative"), std::string::npos) << error;
  EXPECT_FALSE(writer.addFrame(1.0, bgr, std::nan(""), depth, BaseOdometry(), error));
  EXPECT_FALSE(writer.addFrame(1.0, bgr, 1.0, depth, base(std::nan(""), 0.0, 0.0), error));
  EXPECT_NE(error.find("pose"), std::string::npos) << error;
  EXPECT_EQ(writer.frames(), 0);
  EXPECT_TRUE(dataLines(dir / "associations.txt").empty());
  // the yaml exists from the start, so an interrupted recording is still readable
  EXPECT_TRUE(fs::exists(dir / "dataset.yaml"));
  writer.close();
  fs::remove_all(dir);
}

// A dataset name from outside with a newline and quotes: it must not add a line to the index files or a key
// to dataset.yaml.
TEST(TumDatasetWriter, ControlCharactersAndQuotesInTheNameStayOutOfTheFiles) {
  const fs::path dir = freshDirectory("name");
  TumDatasetWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "lab'\n0.0 rgb/../../x.png\nfx: \"1\"", error)) << error;
  writer.close();
  const std::string yaml = slurp(dir / "dataset.yaml");
  EXPECT_NE(yaml.find("name: \"lab0.0 rgb/../../x.pngfx: 1\"\n"), std::string::npos) << yaml;
  EXPECT_EQ(yaml.find("\nfx: \"1\""), std::string::npos);
  EXPECT_TRUE(dataLines(dir / "rgb.txt").empty());  // the header is comments only
  fs::remove_all(dir);
}

// Symlinks planted where the recorder writes: an index file (an ofstream would have truncated the target) or
// a frame's PNG. Both are refused and the target is kept.
TEST(TumDatasetWriter, PlantedSymlinksAreNotFollowed) {
  const fs::path victim = fs::temp_directory_path() / ("kinect_vo_tum_writer_victim_" + std::to_string(::getpid()));
  std::ofstream(victim) << "keep";
  const fs::path dir = freshDirectory("symlinks");
  fs::create_directories(dir);
  fs::create_symlink(victim, dir / "odometry.txt");
  TumDatasetWriter writer;
  std::string error;
  EXPECT_FALSE(writer.open(dir.string(), "links", error));
  EXPECT_NE(error.find("odometry.txt"), std::string::npos) << error;
  EXPECT_EQ(slurp(victim), "keep");
  fs::remove_all(dir);

  ASSERT_TRUE(writer.open(dir.string(), "links", error)) << error;
  fs::create_symlink(victim, dir / "rgb" / "1.000000.png");
  const cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat depth(4, 4, CV_16UC1, cv::Scalar(1000));
  EXPECT_FALSE(writer.addFrame(1.0, bgr, 1.0, depth, BaseOdometry(), error));
  EXPECT_NE(error.find("symbolic link"), std::string::npos) << error;
  EXPECT_EQ(slurp(victim), "keep");
  EXPECT_TRUE(writer.addFrame(2.0, bgr, 2.0, depth, BaseOdometry(), error)) << error;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "rgb"), fs::directory_iterator()), 2);  // no temporaries
  writer.close();
  fs::remove_all(dir);
  fs::remove(victim);
}

TEST(BaseOdometryAt, InterpolatesBetweenTheTwoPosesAroundAFrame) {
  std::deque<BaseOdometry> odometry;
  for (int i = 0; i < 3; ++i) {
    BaseOdometry o = base(0.2 * i, -0.1 * i, 0.5 * i);
    o.stamp = 10.0 + 0.02 * i;
    odometry.push_back(o);
  }
  const auto p = baseOdometryAt(odometry, 10.03, 0.1);
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->stamp, 10.03);
  EXPECT_NEAR(p->x, 0.3, 1e-9);
  EXPECT_NEAR(p->y, -0.15, 1e-9);
  EXPECT_NEAR(p->theta, 0.75, 1e-9);
  // Just outside the odometry: the nearest pose within the tolerance, nothing beyond it.
  ASSERT_TRUE(baseOdometryAt(odometry, 9.95, 0.1));
  EXPECT_DOUBLE_EQ(baseOdometryAt(odometry, 9.95, 0.1)->x, 0.0);
  EXPECT_DOUBLE_EQ(baseOdometryAt(odometry, 10.1, 0.1)->x, 0.4);
  EXPECT_FALSE(baseOdometryAt(odometry, 9.85, 0.1));
  EXPECT_FALSE(baseOdometryAt(odometry, 10.2, 0.1));
  EXPECT_FALSE(baseOdometryAt({}, 10.0, 0.1));
  EXPECT_FALSE(baseOdometryAt(odometry, std::nan(""), 0.1));
}

TEST(BaseOdometryAt, TakesTheHeadingTheShortWayRoundAndRefusesGaps) {
  std::deque<BaseOdometry> odometry{base(0.0, 0.0, 3.0), base(1.0, 0.0, -3.0)};
  odometry[0].stamp = 1.0;
  odometry[1].stamp = 1.1;
  const auto p = baseOdometryAt(odometry, 1.05, 0.1);
  ASSERT_TRUE(p);
  // 3 rad to -3 rad is 0.28 rad through pi, not 6 rad through 0.
  EXPECT_NEAR(std::fabs(p->theta), M_PI, 1e-9);
  odometry[1].stamp = 1.3;  // 0.3 s without odometry around the frame: more than twice the tolerance
  EXPECT_FALSE(baseOdometryAt(odometry, 1.05, 0.1));
}
