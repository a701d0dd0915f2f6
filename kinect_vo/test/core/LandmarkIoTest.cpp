#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <limits>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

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

// The save id saveLandmarks puts in the PCD header ("# kinect_vo_save_id <id>").
std::string saveIdOf(const std::string& pcd) {
  const std::string key = "# kinect_vo_save_id ";
  const auto at = pcd.find(key);
  if (at == std::string::npos) return "";
  return pcd.substr(at + key.size(), pcd.find('\n', at) - at - key.size());
}

// A binary PCD header of our layout with the given POINTS line and `body` after it; no save id.
std::string pcdWith(const std::string& points_line, const std::string& body, const std::string& extra = "") {
  return "VERSION 0.7\nFIELDS x y z observations\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n" + extra + points_line +
         "\nDATA binary\n" + body;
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
  EXPECT_NE(error.find("cannot open the directory"), std::string::npos) << error;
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
  const std::string id = saveIdOf(readAll(path));
  ASSERT_EQ(id.size(), 16u);
  ASSERT_EQ(
      writeFileAtomically(descriptorPathFor(path), "KINECT_VO_DESCRIPTORS 2 2 32 " + id + "\n" + std::string(64, 'd')),
      "");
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

// The trigger of issue 12: a landmark file declaring 9e18 points made the reader resize a vector to it
// (std::length_error in the VO's subscription callback). Now every count is checked against the bytes
// there are, in 64-bit arithmetic, before anything is allocated.
TEST(LandmarkIo, AbsurdCountsAreRefusedBeforeAnythingIsAllocated) {
  SavedLandmarks out;
  const std::string desc = "KINECT_VO_DESCRIPTORS 1 0 32\n";
  std::string why = parseLandmarks(pcdWith("POINTS 9000000000000000000", std::string(32, '\0')), desc, "x.pcd", out);
  EXPECT_NE(why.find("declares 9000000000000000000 points"), std::string::npos) << why;
  // Beyond 64 bits, negative, not a number, WIDTH x HEIGHT wrapping to POINTS.
  for (const char* line : {"POINTS 99999999999999999999999", "POINTS -1", "POINTS 3x", "POINTS"})
    EXPECT_NE(parseLandmarks(pcdWith(line, ""), desc, "x.pcd", out), "") << line;
  why = parseLandmarks(pcdWith("POINTS 0", "", "WIDTH 4294967296\nHEIGHT 4294967296\n"), desc, "x.pcd", out);
  EXPECT_NE(why.find("WIDTH x HEIGHT"), std::string::npos) << why;
  // Field sizes that would make a row wrap, or are not a C type.
  EXPECT_NE(parseLandmarks("FIELDS x y z\nSIZE 4 4 4294967300\nTYPE F F F\nPOINTS 0\nDATA binary\n", desc, "x", out),
            "");
  EXPECT_NE(parseLandmarks("FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nPOINTS 0\nDATA binary\n", desc, "x", out), "");
  // The descriptor file's counts too.
  const std::string one_point = pcdWith("POINTS 1", std::string(16, '\0'));
  why = parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 1 1 9000000000000000000\n", "x.pcd", out);
  EXPECT_NE(why, "");
  why = parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 1 1 32\n" + std::string(31, 'd'), "x.pcd", out);
  EXPECT_NE(why.find("truncated"), std::string::npos) << why;
  why = parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 1 1 32\n" + std::string(33, 'd'), "x.pcd", out);
  EXPECT_NE(why.find("after its descriptors"), std::string::npos) << why;
  // Values just past their bounds: an unknown version, descriptors wider than 4096 bytes.
  EXPECT_NE(parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 3 1 32 x\n" + std::string(32, 'd'), "x.pcd", out), "");
  EXPECT_NE(parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 1 1 4097\n" + std::string(4097, 'd'), "x.pcd", out), "");
  ASSERT_EQ(parseLandmarks(one_point, "KINECT_VO_DESCRIPTORS 1 1 32\n" + std::string(32, 'd'), "x.pcd", out), "");
  EXPECT_EQ(out.size(), 1u);  // an id-less pair of an earlier version still loads
}

TEST(LandmarkIo, NonFiniteAndOutOfRangeValuesAreRefusedOrClamped) {
  SavedLandmarks out;
  const std::string desc = "KINECT_VO_DESCRIPTORS 1 1 1\nd";
  const std::string ascii = "FIELDS x y z observations\nSIZE 4 4 4 4\nTYPE F F F U\nPOINTS 1\nDATA ascii\n";
  EXPECT_NE(parseLandmarks(ascii + "1e300 0 1 2\n", desc, "x", out).find("non-finite"), std::string::npos);
  EXPECT_NE(parseLandmarks(ascii + "nan 0 1 2\n", desc, "x", out), "");
  EXPECT_NE(parseLandmarks(ascii + "0 0 1 nan\n", desc, "x", out), "");
  ASSERT_EQ(parseLandmarks(ascii + "0 0 1 1e20\n", desc, "x", out), "");
  EXPECT_EQ(out.observations[0], std::numeric_limits<int>::max());
  ASSERT_EQ(parseLandmarks(ascii + "0 0 1 -5\n", desc, "x", out), "");
  EXPECT_EQ(out.observations[0], 0);
  float inf = std::numeric_limits<float>::infinity();
  std::string row(16, '\0');
  std::memcpy(&row[0], &inf, 4);
  EXPECT_NE(parseLandmarks(pcdWith("POINTS 1", row), desc, "x", out), "");
  SavedLandmarks bad = threeLandmarks();
  bad.positions[1].x() = std::numeric_limits<float>::quiet_NaN();
  const std::string dir = tempDir();
  EXPECT_NE(saveLandmarks(dir + "/nan.pcd", bad), "");
}

// The pair is written through one writeFilesAtomically call (.desc renamed first, then .pcd), and both
// headers carry the save's id. A crash between the two renames leaves the new .desc beside the old
// .pcd: simulated here by putting a later save's .desc beside an earlier .pcd. It is refused with the
// reason instead of pairing landmarks with another map's descriptors.
TEST(LandmarkIo, APcdAndADescOfDifferentSavesAreNeverLoadedTogether) {
  const std::string dir = tempDir();
  const std::string first = dir + "/first.pcd", second = dir + "/second.pcd";
  SavedLandmarks other = threeLandmarks();
  other.descriptors.setTo(7);
  ASSERT_EQ(saveLandmarks(first, threeLandmarks()), "");
  ASSERT_EQ(saveLandmarks(second, other), "");  // same count and width: only the id tells them apart
  EXPECT_NE(saveIdOf(readAll(first)), saveIdOf(readAll(second)));
  ASSERT_EQ(writeFileAtomically(descriptorPathFor(first), readAll(descriptorPathFor(second))), "");
  SavedLandmarks out;
  const std::string why = loadLandmarks(first, out);
  EXPECT_NE(why.find("belongs to another save"), std::string::npos) << why;
  EXPECT_EQ(out.size(), 0u);
  // An old .desc (no id) beside a new .pcd is refused too.
  ASSERT_EQ(saveLandmarks(first, threeLandmarks()), "");
  ASSERT_EQ(writeFileAtomically(descriptorPathFor(first), "KINECT_VO_DESCRIPTORS 1 3 32\n" + std::string(96, 'd')), "");
  EXPECT_NE(loadLandmarks(first, out), "");
  // Saved again, the pair loads.
  ASSERT_EQ(saveLandmarks(first, threeLandmarks()), "");
  ASSERT_EQ(loadLandmarks(first, out), "");
  EXPECT_EQ(out.size(), 3u);
}

// The landmark PCD is a PCD like any other: PCL's own loader reads what saveLandmarks wrote, and
// loadLandmarks reads what PCL's savers write (no observations field: every count is 1; no save id:
// an id-less descriptor file of the first version goes with it).
TEST(LandmarkIo, PcdFilesInterchangeWithPcl) {
  const std::string dir = tempDir();
  const SavedLandmarks saved = threeLandmarks();
  for (bool binary : {true, false}) {
    const std::string ours = dir + (binary ? "/ours_binary.pcd" : "/ours_ascii.pcd");
    ASSERT_EQ(saveLandmarks(ours, saved, binary), "");
    pcl::PointCloud<pcl::PointXYZ> cloud;
    ASSERT_EQ(pcl::io::loadPCDFile(ours, cloud), 0);
    ASSERT_EQ(cloud.size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(cloud[i].getVector3fMap().isApprox(saved.positions[i], 1e-6f));
    pcl::PCLPointCloud2 blob;
    ASSERT_EQ(pcl::io::loadPCDFile(ours, blob), 0);
    ASSERT_EQ(blob.fields.size(), 4u);
    EXPECT_EQ(blob.fields[3].name, "observations");
    EXPECT_EQ(blob.fields[3].datatype, pcl::PCLPointField::UINT32);

    const std::string theirs = dir + (binary ? "/theirs_binary.pcd" : "/theirs_ascii.pcd");
    ASSERT_EQ(binary ? pcl::io::savePCDFileBinary(theirs, cloud) : pcl::io::savePCDFileASCII(theirs, cloud), 0);
    ASSERT_EQ(writeFileAtomically(descriptorPathFor(theirs), "KINECT_VO_DESCRIPTORS 1 3 32\n" + std::string(96, 'd')),
              "");
    SavedLandmarks loaded;
    ASSERT_EQ(loadLandmarks(theirs, loaded), "");
    ASSERT_EQ(loaded.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      EXPECT_TRUE(loaded.positions[i].isApprox(saved.positions[i], 1e-6f));
      EXPECT_EQ(loaded.observations[i], 1);
    }
  }
}
