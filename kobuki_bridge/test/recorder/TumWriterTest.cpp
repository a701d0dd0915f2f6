// The recording format: files, index lines, 16-bit depth, RGB order, dataset.yaml keys.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "kobuki_bridge/tum_writer.h"

using namespace kobuki_bridge;
namespace fs = std::filesystem;

namespace
{
fs::path freshDirectory(const std::string& name)
{
  const fs::path dir = fs::temp_directory_path() / ("kobuki_tum_writer_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::vector<std::string> dataLines(const fs::path& file)
{
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#')
      lines.push_back(line);
  return lines;
}

std::string slurp(const fs::path& file)
{
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST(TumWriterTest, WritesFramesIndexesOdometryAndYaml)
{
  const fs::path dir = freshDirectory("frames");
  TumWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "living_room", error)) << error;
  CameraIntrinsics camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = 525.0;
  camera.fy = 525.5;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.distortion = {0.1, -0.2, 0.001, 0.002, 0.05};
  writer.setCamera(camera, true);

  cv::Mat rgb(6, 8, CV_8UC3, cv::Scalar(10, 20, 30));  // R=10, G=20, B=30
  cv::Mat depth_mm(6, 8, CV_16UC1, cv::Scalar(4321));
  depth_mm.at<uint16_t>(0, 0) = 0;
  cv::Mat depth_m(6, 8, CV_32FC1, cv::Scalar(1.5f));
  depth_m.at<float>(1, 1) = std::nanf("");
  depth_m.at<float>(2, 2) = 70.0f;  // beyond 16-bit millimetres
  BasePose pose{1.25, -0.5, 0.3};
  ASSERT_TRUE(writer.addFrame(100.000001, rgb, 100.010002, depth_mm, pose, error)) << error;
  ASSERT_TRUE(writer.addFrame(100.033, rgb, 100.040, depth_m, BasePose{1.3, -0.5, 0.31}, error)) << error;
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
  std::istringstream o(odom[0]);
  double t, x, y, theta;
  o >> t >> x >> y >> theta;
  EXPECT_DOUBLE_EQ(t, 100.000001);
  EXPECT_DOUBLE_EQ(x, 1.25);
  EXPECT_DOUBLE_EQ(y, -0.5);
  EXPECT_DOUBLE_EQ(theta, 0.3);

  const cv::Mat rgb_back = cv::imread((dir / "rgb/100.000001.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(rgb_back.type(), CV_8UC3);
  EXPECT_EQ(rgb_back.at<cv::Vec3b>(3, 3), cv::Vec3b(30, 20, 10));  // stored as a true RGB PNG (BGR in OpenCV)
  const cv::Mat depth_back = cv::imread((dir / "depth/100.010002.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_back.type(), CV_16UC1);
  EXPECT_EQ(depth_back.at<uint16_t>(3, 3), 4321);
  EXPECT_EQ(depth_back.at<uint16_t>(0, 0), 0);
  const cv::Mat metres_back = cv::imread((dir / "depth/100.040000.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(metres_back.type(), CV_16UC1);
  EXPECT_EQ(metres_back.at<uint16_t>(3, 3), 1500);
  EXPECT_EQ(metres_back.at<uint16_t>(1, 1), 0);  // NaN -> invalid
  EXPECT_EQ(metres_back.at<uint16_t>(2, 2), 0);  // out of range -> invalid

  const std::string yaml = slurp(dir / "dataset.yaml");
  for (const char* key : {"name: \"living_room\"", "frames: 2", "width: 8", "height: 6", "fx: 525\n", "fy: 525.5",
                          "cx: 319.5", "cy: 239.5", "distortion: [0.1, -0.2, 0.001, 0.002, 0.05]", "depth_scale: 1000",
                          "depth_invalid: 0", "depth_registered_to_rgb: true"})
    EXPECT_NE(yaml.find(key), std::string::npos) << key << "\n" << yaml;
  fs::remove_all(dir);
}

TEST(TumWriterTest, RefusesToOverwriteADataset)
{
  const fs::path dir = freshDirectory("overwrite");
  {
    TumWriter writer;
    std::string error;
    ASSERT_TRUE(writer.open(dir.string(), "first", error)) << error;
  }
  TumWriter again;
  std::string error;
  EXPECT_FALSE(again.open(dir.string(), "second", error));
  EXPECT_NE(error.find("already holds a dataset"), std::string::npos);
  fs::remove_all(dir);
}

TEST(TumWriterTest, RejectsWrongImageTypes)
{
  const fs::path dir = freshDirectory("types");
  TumWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "types", error)) << error;
  const cv::Mat gray(4, 4, CV_8UC1, cv::Scalar(0));
  const cv::Mat rgb(4, 4, CV_8UC3, cv::Scalar(0));
  const cv::Mat depth8(4, 4, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(writer.addFrame(1.0, gray, 1.0, cv::Mat(4, 4, CV_16UC1), BasePose(), error));
  EXPECT_FALSE(writer.addFrame(1.0, rgb, 1.0, depth8, BasePose(), error));
  EXPECT_NE(error.find("16UC1"), std::string::npos);
  EXPECT_EQ(writer.frames(), 0);
  // the yaml exists from the start, so an interrupted recording is still readable
  EXPECT_TRUE(fs::exists(dir / "dataset.yaml"));
  writer.close();
  fs::remove_all(dir);
}

// A dataset name from outside with a newline and quotes: it must not add a line to the index files or a
// key to dataset.yaml.
TEST(TumWriterTest, ControlCharactersAndQuotesInTheNameStayOutOfTheFiles)
{
  const fs::path dir = freshDirectory("name");
  TumWriter writer;
  std::string error;
  ASSERT_TRUE(writer.open(dir.string(), "lab'\n0.0 rgb/../../x.png\nfx: \"1\"", error)) << error;
  writer.close();
  const std::string yaml = slurp(dir / "dataset.yaml");
  EXPECT_NE(yaml.find("name: \"lab0.0 rgb/../../x.pngfx: 1\"\n"), std::string::npos) << yaml;
  EXPECT_EQ(yaml.find("\nfx: \"1\""), std::string::npos);
  EXPECT_TRUE(dataLines(dir / "rgb.txt").empty());  // the header is comments only
  fs::remove_all(dir);
}

// Symlinks planted where the recorder writes: an index file (an ofstream would have truncated the
// target) or a frame's PNG. Both are refused and the target is kept.
TEST(TumWriterTest, PlantedSymlinksAreNotFollowed)
{
  const fs::path victim = fs::temp_directory_path() / ("kobuki_tum_writer_victim_" + std::to_string(::getpid()));
  std::ofstream(victim) << "keep";
  const fs::path dir = freshDirectory("symlinks");
  fs::create_directories(dir);
  fs::create_symlink(victim, dir / "odometry.txt");
  TumWriter writer;
  std::string error;
  EXPECT_FALSE(writer.open(dir.string(), "links", error));
  EXPECT_NE(error.find("odometry.txt"), std::string::npos) << error;
  EXPECT_EQ(slurp(victim), "keep");
  fs::remove_all(dir);

  ASSERT_TRUE(writer.open(dir.string(), "links", error)) << error;
  fs::create_symlink(victim, dir / "rgb" / "1.000000.png");
  const cv::Mat rgb(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat depth(4, 4, CV_16UC1, cv::Scalar(1000));
  EXPECT_FALSE(writer.addFrame(1.0, rgb, 1.0, depth, BasePose(), error));
  EXPECT_NE(error.find("symbolic link"), std::string::npos) << error;
  EXPECT_EQ(slurp(victim), "keep");
  EXPECT_TRUE(writer.addFrame(2.0, rgb, 2.0, depth, BasePose(), error)) << error;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "rgb"), fs::directory_iterator()), 2);  // no temporaries
  writer.close();
  fs::remove_all(dir);
  fs::remove(victim);
}
