#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "kinect_vo/landmark_io.h"
#include "kinect_vo/pose_estimator.h"
#include "synthetic_scene.h"

using namespace kinect_vo;

namespace {

std::string tempDir() {
  std::string pattern = ::testing::TempDir() + "landmark_io_XXXXXX";
  const char* dir = ::mkdtemp(&pattern[0]);
  return dir ? dir : "";
}

SavedLandmarks threeLandmarks() {
  SavedLandmarks s;
  s.positions = {{0.f, 0.f, 1.f}, {1.5f, -0.25f, 2.f}, {-3.f, 0.125f, 4.5f}};
  s.observations = {1, 4, 9};
  s.descriptors.create(3, 32, CV_8UC1);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 32; ++c) s.descriptors.at<uint8_t>(r, c) = static_cast<uint8_t>(r * 32 + c);
  return s;
}

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

TEST(LandmarkIo, RoundTripsBinaryAndAscii) {
  const std::string dir = tempDir();
  ASSERT_FALSE(dir.empty());
  const SavedLandmarks saved = threeLandmarks();
  for (bool binary : {true, false}) {
    const std::string path = dir + (binary ? "/binary.pcd" : "/ascii.pcd");
    ASSERT_EQ(saveLandmarks(path, saved, binary), "");
    SavedLandmarks loaded;
    ASSERT_EQ(loadLandmarks(path, loaded), "");
    ASSERT_EQ(loaded.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_TRUE(loaded.positions[i].isApprox(saved.positions[i], 1e-6f));
      EXPECT_EQ(loaded.observations[i], saved.observations[i]);
    }
    EXPECT_EQ(cv::norm(loaded.descriptors, saved.descriptors, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ(descriptorPathFor(dir + "/binary.pcd"), dir + "/binary.desc");
}

TEST(LandmarkIo, FailedSaveLeavesTheOldFileAndReportsWhy) {
  const std::string dir = tempDir();
  const std::string path = dir + "/map.pcd";
  ASSERT_EQ(saveLandmarks(path, threeLandmarks()), "");
  const std::string before = readAll(path);
  // An inconsistent map is refused before anything is written.
  SavedLandmarks broken = threeLandmarks();
  broken.observations.pop_back();
  EXPECT_NE(saveLandmarks(path, broken), "");
  EXPECT_EQ(readAll(path), before);
  // A directory that does not exist: a reason, no exception.
  const std::string error = saveLandmarks(dir + "/missing/map.pcd", threeLandmarks());
  EXPECT_NE(error.find("cannot create"), std::string::npos) << error;
  EXPECT_NE(writeFileAtomically(dir + "/missing/x.txt", "x"), "");
}

TEST(LandmarkIo, RejectsTruncatedAndMismatchedFiles) {
  const std::string dir = tempDir();
  const std::string path = dir + "/map.pcd";
  ASSERT_EQ(saveLandmarks(path, threeLandmarks()), "");
  const std::string pcd = readAll(path);
  ASSERT_EQ(writeFileAtomically(path, pcd.substr(0, pcd.size() - 5)), "");
  SavedLandmarks out;
  EXPECT_NE(loadLandmarks(path, out).find("truncated"), std::string::npos);
  EXPECT_EQ(out.size(), 0u);
  ASSERT_EQ(saveLandmarks(path, threeLandmarks()), "");
  ASSERT_EQ(writeFileAtomically(descriptorPathFor(path), "KINECT_VO_DESCRIPTORS 1 2 32\n"), "");
  EXPECT_NE(loadLandmarks(path, out).find("2 descriptors for 3"), std::string::npos);
  EXPECT_NE(loadLandmarks(dir + "/nothing.pcd", out), "");
}

TEST(LandmarkIo, SeededEstimatorLocalisesInTheSavedMap) {
  const kinect_vo::testing::SyntheticScene scene;
  VoConfig config = VoConfig::defaults();
  FeatureFrontend frontend(config);
  PoseEstimator first(config);
  // Map from the origin, then save it as seen from a frame shifted by 1 m along x.
  FrameFeatures features;
  frontend.process(scene.render(Eigen::Isometry3d::Identity(), 0.0), features);
  ASSERT_EQ(first.estimate(features).state, TrackingState::kTracking);
  Eigen::Isometry3d saved_T_world = Eigen::Isometry3d::Identity();
  saved_T_world.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  SavedLandmarks saved;
  collectLandmarks(first.map(), saved_T_world, saved);
  ASSERT_GT(saved.size(), 50u);

  // A camera 5 cm right of the original origin, seen by an estimator seeded with the saved map: its pose in
  // the saved frame is 1.05 m along x.
  PoseEstimator second(config);
  FrameFeatures seed;
  seedFrameFromLandmarks(saved, features.camera, 0.0, seed);
  ASSERT_EQ(second.estimate(seed).state, TrackingState::kTracking);
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(0.05, 0.0, 0.0);
  frontend.process(scene.render(moved, 1.0), features);
  const FrameResult r = second.estimate(features);
  ASSERT_TRUE(r.tracked()) << toString(r.state) << ": " << r.reason;
  EXPECT_NEAR(r.world_T_camera.translation().x(), 1.05, 0.02);
  EXPECT_NEAR(r.world_T_camera.translation().y(), 0.0, 0.02);
}
