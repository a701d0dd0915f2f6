// The offline runner's map stage: frames, which frames enter the map, the staged pipeline with the map stage
// against the sequential path, and map.bt as OctoMap reads it.

#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tracker.h"
#include "kinect_vo/visual_odometry.h"
#include "map_stage.h"
#include "synthetic_scene.h"

using namespace kinect_vo;

namespace {

/// An organised cloud of a wall `depth` metres in front of the camera, 640x480 like the front-end's.
cv::Mat wallCloud(float depth) {
  const CameraModel camera = kinect_vo::testing::kinectCamera();
  cv::Mat cloud(camera.height, camera.width, CV_32FC3);
  for (int v = 0; v < cloud.rows; ++v)
    for (int u = 0; u < cloud.cols; ++u) {
      const Eigen::Vector3f p = camera.backProject(u, v, depth);
      cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(p.x(), p.y(), p.z());
    }
  return cloud;
}

FrameResult resultWithState(TrackingState state) {
  FrameResult r;
  r.state = state;
  return r;
}

octomap_sink::MapParams tenCentimetres() {
  octomap_sink::MapParams p;
  p.resolution = 0.10;
  return p;
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = ::testing::TempDir() + "kinect_vo_map_stage_XXXXXX";
    path_ = ::mkdtemp(&pattern[0]) ? pattern : std::string();
  }
  ~TempDir() {
    if (path_.empty()) return;
    for (const std::string& f : files_) std::remove(f.c_str());
    ::rmdir(path_.c_str());
  }
  std::string file(const std::string& name) {
    files_.push_back(path_ + "/" + name);
    return files_.back();
  }
  bool ok() const { return !path_.empty(); }

 private:
  std::string path_;
  std::vector<std::string> files_;
};

}  // namespace

TEST(MapStage, InsertsAtThePoseAsTheMapServerRebuildsItFromTheMessage) {
  // A rotation whose quaternion does not round-trip bit for bit: the map stage must insert at the rebuilt pose.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()) * Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.123456789, -2.5, 0.75);
  MapStage stage(tenCentimetres());
  const cv::Mat cloud = wallCloud(2.0f);
  ASSERT_TRUE(stage.add(resultWithState(TrackingState::kTracking), pose, cloud));
  // What the map server does with the same cloud and the pose it rebuilt from vo/camera_pose.
  octomap_sink::OccupancyMap server(tenCentimetres());
  server.insertCloud(cloud.ptr<float>(), cloud.total(), 3, throughPoseMessage(pose));
  EXPECT_EQ(stage.map().toFullBytes(), server.toFullBytes());
  EXPECT_GT(stage.map().leafCounts().occupied, 0u);
}

TEST(MapStage, ANonFinitePoseNeverEntersTheMap) {
  MapStage stage(tenCentimetres());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(stage.add(resultWithState(TrackingState::kTracking), pose, wallCloud(2.0f)));
  EXPECT_EQ(stage.skippedUntracked(), 1u);
  EXPECT_EQ(stage.map().leafCounts().occupied, 0u);
}

TEST(MapStage, OnlyTrackedFramesEnterTheMap) {
  MapStage stage(tenCentimetres());
  // The default mount: a level camera at height 0, so the map frame is z up with x along its view.
  const Eigen::Isometry3d mount = planarMountFromParams(PlanarParams());
  const cv::Mat cloud = wallCloud(2.0f);
  EXPECT_FALSE(stage.add(resultWithState(TrackingState::kLost), mount, cloud));
  EXPECT_FALSE(stage.add(resultWithState(TrackingState::kRejected), mount, cloud));
  EXPECT_EQ(stage.skippedUntracked(), 2u);
  EXPECT_EQ(stage.map().leafCounts().occupied, 0u);
  EXPECT_TRUE(stage.insertMs().empty());

  EXPECT_TRUE(stage.add(resultWithState(TrackingState::kTracking), mount, cloud));
  EXPECT_FALSE(stage.add(resultWithState(TrackingState::kStatic), mount, cv::Mat()));  // no cloud: skipped, counted
  EXPECT_EQ(stage.skippedNoCloud(), 1u);
  ASSERT_EQ(stage.insertMs().size(), 1u);
  EXPECT_GT(stage.map().leafCounts().occupied, 0u);
  // The wall 2 m in front of the first camera is at map x = 2 (voxel faces at 0.1 m steps).
  const Eigen::AlignedBox3d box = stage.map().occupiedBounds();
  ASSERT_FALSE(box.isEmpty());
  EXPECT_NEAR(box.min().x(), 2.0, 0.1 + 1e-9);
  EXPECT_NEAR(box.max().x(), 2.1, 0.1 + 1e-9);
  EXPECT_LT(box.min().z(), 0.0);  // the wall spans above and below the camera
  EXPECT_GT(box.max().z(), 0.0);
}

TEST(MapStage, StagedPipelineWithTheMapEqualsTheSequentialPath) {
  const std::vector<RgbdFrame> input = kinect_vo::testing::slowMotionFrames(20);
  const VoConfig config = VoConfig::defaults();

  FeatureFrontend frontend(config);
  Tracker sequential(config);
  MapStage sequential_map(tenCentimetres());
  std::vector<Eigen::Isometry3d> expected;
  FrameFeatures features;
  for (const RgbdFrame& f : input) {
    frontend.process(f, features);
    const TrackedFrame t = sequential.track(features);
    expected.push_back(t.fixed_T_camera);
    sequential_map.add(t.result, t.fixed_T_camera, features.cloud);
  }
  ASSERT_GT(sequential_map.insertMs().size(), 15u);

  MapStage staged_map(tenCentimetres());
  std::mutex m;
  std::vector<Eigen::Isometry3d> got;
  {
    StagedPipeline pipeline(
        config, /*drop_when_busy=*/false,
        [&](const PipelineItem& item) {
          std::lock_guard<std::mutex> lock(m);
          got.push_back(item.tracked.fixed_T_camera);
        },
        [&](const PipelineItem& item) {
          staged_map.add(item.result, item.tracked.fixed_T_camera, item.features.cloud);
        });
    for (std::size_t i = 0; i < input.size(); ++i) {
      RgbdFrame copy = input[i];
      pipeline.submit(static_cast<std::int64_t>(i), std::move(copy));
    }
    pipeline.finish();
    EXPECT_EQ(pipeline.counts().dropped_before_map, 0);
  }
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(got[i].isApprox(expected[i], 1e-12)) << i;
  EXPECT_EQ(staged_map.insertMs().size(), sequential_map.insertMs().size());
  // Same clouds at the same poses in the same order: the same tree, node for node.
  EXPECT_EQ(staged_map.map().toFullBytes(), sequential_map.map().toFullBytes());
}

TEST(MapStage, SavedMapIsAnOctomapBinaryFile) {
  TempDir dir;
  ASSERT_TRUE(dir.ok());
  MapStage stage(tenCentimetres());
  const FrameResult tracked = resultWithState(TrackingState::kTracking);
  Eigen::Isometry3d pose = planarMountFromParams(PlanarParams());
  stage.add(tracked, pose, wallCloud(2.0f));
  pose.translation() = Eigen::Vector3d(0.3, 0.0, 0.2);
  stage.add(tracked, pose, wallCloud(1.5f));
  const std::string path = dir.file("map.bt");
  ASSERT_EQ(stage.map().saveBt(path), "");

  octomap::OcTree tree(0.5);  // OctoMap's own reader: header, resolution and the tree
  ASSERT_TRUE(tree.readBinary(path));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.10);
  std::size_t occupied = 0;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it)
    if (tree.isNodeOccupied(*it)) ++occupied;
  EXPECT_EQ(occupied, stage.map().leafCounts().occupied);
  EXPECT_GT(occupied, 0u);
}
