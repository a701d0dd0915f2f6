#include <octomap_sink/keyframe_clouds.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <tuple>

using octomap_sink::KeyframeClouds;
using octomap_sink::OccupancyMap;
using octomap_sink::RebuildStats;
using octomap_sink::voxelFilterCloud;
namespace st = octomap_sink::test;

namespace {
constexpr double kVoxel = 0.05;

// A camera-frame patch z = 2.0125 for x, y in [0, 0.5) every 5 mm, 2.5 mm off the voxel faces: 10 x 10 voxels of
// 0.05 m, 100 points in each.
st::Cloud cameraPatch() {
  st::Cloud cloud;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) {
      cloud.push_back(float(0.0025 + 0.005 * j));
      cloud.push_back(float(0.0025 + 0.005 * i));
      cloud.push_back(2.0125f);
    }
  return cloud;
}

std::tuple<long, long, long> voxelOf(const float* p) {
  return {long(std::floor(p[0] / kVoxel)), long(std::floor(p[1] / kVoxel)), long(std::floor(p[2] / kVoxel))};
}

// A camera at the origin looking along +x at the wall x = 2.05 (map frame), 1 m x 1 m, every 1 cm.
st::Cloud wallCloud(const Eigen::Isometry3d& camera) {
  st::Cloud cloud;
  st::addWallX(cloud, camera, 2.05, -0.495, 0.495, -0.495, 0.495, 0.01);
  return cloud;
}

bool occupiedAt(const OccupancyMap& map, double x, double y, double z) {
  const octomap::OcTreeNode* node = map.tree().search(x, y, z);
  return node != nullptr && map.tree().isNodeOccupied(node);
}

// Pose lookup over a fixed table, as the map server's graph gives it.
struct PoseTable {
  std::map<std::int64_t, Eigen::Isometry3d> poses;
  bool operator()(std::int64_t id, Eigen::Isometry3d& pose) const {
    const auto found = poses.find(id);
    if (found == poses.end()) return false;
    pose = found->second;
    return true;
  }
};
}  // namespace

TEST(VoxelFilterCloud, KeepsTheFirstPointOfEachVoxel) {
  const st::Cloud cloud = cameraPatch();
  const std::vector<float> kept = voxelFilterCloud(cloud.data(), st::pointCount(cloud), 3, kVoxel, 100000);
  ASSERT_EQ(kept.size(), 3u * 100);
  std::set<std::tuple<long, long, long>> voxels;
  for (std::size_t i = 0; i < kept.size(); i += 3) EXPECT_TRUE(voxels.insert(voxelOf(&kept[i])).second) << i / 3;
  // The first point of the first voxel is the cloud's first point, bit for bit, not a voxel centre.
  EXPECT_EQ(kept[0], cloud[0]);
  EXPECT_EQ(kept[1], cloud[1]);
  EXPECT_EQ(kept[2], cloud[2]);
  // Every kept point is one of the cloud's, and the first of its voxel in cloud order.
  std::set<std::tuple<long, long, long>> seen;
  std::size_t next = 0;
  for (std::size_t i = 0; i < st::pointCount(cloud); ++i)
    if (seen.insert(voxelOf(&cloud[3 * i])).second) {
      ASSERT_LT(next, kept.size());
      EXPECT_EQ(kept[next], cloud[3 * i]);
      EXPECT_EQ(kept[next + 1], cloud[3 * i + 1]);
      next += 3;
    }
  EXPECT_EQ(next, kept.size());
}

TEST(VoxelFilterCloud, KeepsAtMostMaxPointsSpreadOverTheCloud) {
  const st::Cloud cloud = cameraPatch();
  const std::vector<float> kept = voxelFilterCloud(cloud.data(), st::pointCount(cloud), 3, kVoxel, 30);
  ASSERT_EQ(kept.size(), 3u * 30);
  std::set<std::tuple<long, long, long>> voxels;
  float min_y = 1e9f, max_y = -1e9f;
  for (std::size_t i = 0; i < kept.size(); i += 3) {
    EXPECT_TRUE(voxels.insert(voxelOf(&kept[i])).second);
    min_y = std::min(min_y, kept[i + 1]);
    max_y = std::max(max_y, kept[i + 1]);
  }
  // Spread: the first and the last voxel rows are both represented, not only the top of the image.
  EXPECT_LT(min_y, 0.05f);
  EXPECT_GT(max_y, 0.40f);

  EXPECT_TRUE(voxelFilterCloud(cloud.data(), st::pointCount(cloud), 3, kVoxel, 0).empty());
}

TEST(VoxelFilterCloud, DropsNonFiniteAndNonPositiveDepth) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> cloud = {
      nan, 0.f, 1.f,  0.f, nan, 1.f, 0.f, 0.f, nan,  // NaN anywhere
      inf, 0.f, 1.f,  0.f, 0.f, inf,                 // infinities
      0.f, 0.f, 0.f,  1.f, 1.f, -1.f,                // z == 0 (no return), behind the camera
      1e30f, 0.f, 1.f,                               // finite but beyond the packed key range
      0.1f, 0.2f, 1.5f,                              // the one good point
  };
  const std::vector<float> kept = voxelFilterCloud(cloud.data(), cloud.size() / 3, 3, kVoxel, 100);
  EXPECT_EQ(kept, (std::vector<float>{0.1f, 0.2f, 1.5f}));
  EXPECT_TRUE(voxelFilterCloud(nullptr, 0, 3, kVoxel, 100).empty());
}

TEST(VoxelFilterCloud, StrideDoesNotChangeTheResult) {
  const st::Cloud cloud = cameraPatch();
  std::vector<float> padded;  // x y z rgb pad pad pad pad, as a PointCloud2 with colour may be laid out
  for (std::size_t i = 0; i < cloud.size(); i += 3) {
    padded.insert(padded.end(), cloud.begin() + i, cloud.begin() + i + 3);
    padded.insert(padded.end(), {7.f, 7.f, 7.f, 7.f, 7.f});
  }
  EXPECT_EQ(voxelFilterCloud(padded.data(), st::pointCount(cloud), 8, kVoxel, 50),
            voxelFilterCloud(cloud.data(), st::pointCount(cloud), 3, kVoxel, 50));
}

TEST(VoxelFilterCloud, RefusesBadArguments) {
  const st::Cloud cloud = cameraPatch();
  for (double voxel : {0.0, -0.05, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()})
    EXPECT_THROW(voxelFilterCloud(cloud.data(), 10, 3, voxel, 10), std::invalid_argument) << voxel;
  EXPECT_THROW(voxelFilterCloud(nullptr, 10, 3, kVoxel, 10), std::invalid_argument);
  EXPECT_THROW(voxelFilterCloud(cloud.data(), 10, 2, kVoxel, 10), std::invalid_argument);
}

TEST(KeyframeClouds, RebuildAtMovedPosesMovesTheOccupiedVoxels) {
  const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d::Zero());
  const st::Cloud wall = wallCloud(camera);
  KeyframeClouds clouds;
  clouds.add(3, 10.0, voxelFilterCloud(wall.data(), st::pointCount(wall), 3, kVoxel, 4000));

  OccupancyMap map;
  PoseTable table;
  table.poses[3] = camera;
  RebuildStats stats;
  ASSERT_TRUE(clouds.rebuild(map, table, nullptr, &stats));
  EXPECT_EQ(stats.keyframes_inserted, 1u);
  EXPECT_GT(stats.points_inserted, 50u);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 0.05));
  EXPECT_FALSE(occupiedAt(map, 2.05, 2.05, 0.05));

  // The back-end moved the keyframe 2 m to the left (+y) and 0.5 m up: so does the wall.
  table.poses[3] = st::opticalPose(Eigen::Vector3d(0.0, 2.0, 0.5));
  ASSERT_TRUE(clouds.rebuild(map, table, nullptr, &stats));
  EXPECT_TRUE(occupiedAt(map, 2.05, 2.05, 0.55));
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, 0.05)) << "the old wall is gone: the map was rebuilt, not added to";
  const Eigen::AlignedBox3d bounds = map.occupiedBounds();
  EXPECT_NEAR(bounds.min().y(), 1.5, 0.11);
  EXPECT_NEAR(bounds.max().y(), 2.5, 0.11);

  // Turned by 90 deg to the left, the wall is at y = 2.05 instead.
  table.poses[3] = st::opticalPose(Eigen::Vector3d::Zero(), M_PI / 2);
  ASSERT_TRUE(clouds.rebuild(map, table));
  EXPECT_TRUE(occupiedAt(map, 0.05, 2.05, 0.05));
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, 0.05));
}

TEST(KeyframeClouds, RebuildInsertsInIdOrderAndIsDeterministic) {
  KeyframeClouds clouds;
  PoseTable table;
  for (int id = 9; id >= 0; --id) {  // added out of order
    const Eigen::Isometry3d pose = st::opticalPose(Eigen::Vector3d(0.1 * id, 0.05 * id, 0.0), 0.05 * id);
    const st::Cloud wall = wallCloud(pose);
    clouds.add(id, id, voxelFilterCloud(wall.data(), st::pointCount(wall), 3, kVoxel, 4000));
    table.poses[id] = pose;
  }
  OccupancyMap a, b;
  ASSERT_TRUE(clouds.rebuild(a, table));
  const KeyframeClouds copy = clouds;  // shares the points
  ASSERT_TRUE(copy.rebuild(b, table));
  EXPECT_EQ(a.toFullBytes(), b.toFullBytes());
  EXPECT_EQ(copy.bytes(), clouds.bytes());

  // The same clouds inserted by hand in id order give the same bytes.
  OccupancyMap by_hand;
  for (int id = 0; id < 10; ++id) {
    const st::Cloud wall = wallCloud(table.poses[id]);
    const std::vector<float> kept = voxelFilterCloud(wall.data(), st::pointCount(wall), 3, kVoxel, 4000);
    by_hand.insertCloud(kept.data(), kept.size() / 3, 3, table.poses[id]);
  }
  EXPECT_EQ(by_hand.toFullBytes(), a.toFullBytes());
}

TEST(KeyframeClouds, KeyframesWithoutOrWithABadPoseAreLeftOut) {
  const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d::Zero());
  const st::Cloud wall = wallCloud(camera);
  KeyframeClouds clouds;
  for (int id : {1, 2, 3}) clouds.add(id, id, voxelFilterCloud(wall.data(), st::pointCount(wall), 3, kVoxel, 4000));
  PoseTable table;
  table.poses[1] = camera;
  Eigen::Isometry3d far = camera;
  far.translation().x() = 1e6;  // outside the map's extent
  table.poses[3] = far;
  OccupancyMap map;
  RebuildStats stats;
  ASSERT_TRUE(clouds.rebuild(map, table, nullptr, &stats));
  EXPECT_EQ(stats.keyframes_inserted, 1u);
  EXPECT_EQ(stats.keyframes_without_pose, 1u);
  EXPECT_EQ(stats.keyframes_bad_pose, 1u);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 0.05));
}

TEST(KeyframeClouds, CancelStopsTheRebuild) {
  KeyframeClouds clouds;
  PoseTable table;
  for (int id = 0; id < 20; ++id) {
    const Eigen::Isometry3d pose = st::opticalPose(Eigen::Vector3d(0.0, 0.5 * id, 0.0));
    const st::Cloud wall = wallCloud(pose);
    clouds.add(id, id, voxelFilterCloud(wall.data(), st::pointCount(wall), 3, kVoxel, 4000));
    table.poses[id] = pose;
  }
  std::atomic<bool> cancel{true};
  OccupancyMap map;
  RebuildStats stats;
  EXPECT_FALSE(clouds.rebuild(map, table, &cancel, &stats));
  EXPECT_EQ(stats.keyframes_inserted, 0u);
  EXPECT_EQ(map.leafCounts().occupied, 0u);

  // Cancelled while running (here: from the pose look-up of the fifth keyframe), it stops before the sixth.
  cancel = false;
  int looked_up = 0;
  auto cancelling = [&](std::int64_t id, Eigen::Isometry3d& pose) {
    if (++looked_up == 5) cancel = true;
    return table(id, pose);
  };
  EXPECT_FALSE(clouds.rebuild(map, cancelling, &cancel, &stats));
  EXPECT_EQ(looked_up, 5);
  EXPECT_EQ(stats.keyframes_inserted, 5u);
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.5 * 10 + 0.05, 0.05));
}

TEST(KeyframeClouds, BytesAreBoundedPerKeyframe) {
  // A full 640 x 480 frame of a slanted floor and wall, 0.5 .. 6 m deep: far more voxels than max_points.
  st::Cloud frame;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const double depth = 0.5 + 5.5 * v / 479.0 + 0.3 * std::sin(u * 0.05);
      frame.push_back(float((u - 319.5) / 525.0 * depth));
      frame.push_back(float((v - 239.5) / 525.0 * depth));
      frame.push_back(float(depth));
    }
  KeyframeClouds clouds;
  EXPECT_EQ(clouds.bytes(), 0u);
  constexpr std::size_t kMaxPoints = 4000;
  const std::vector<float> kept = voxelFilterCloud(frame.data(), st::pointCount(frame), 3, kVoxel, kMaxPoints);
  for (int id = 0; id < 100; ++id) clouds.add(id, id, kept);
  EXPECT_EQ(clouds.size(), 100u);
  EXPECT_EQ(clouds.bytes(), 100 * kMaxPoints * 3 * sizeof(float)) << "full keyframes, no spare capacity";
  EXPECT_LE(clouds.bytes() / clouds.size(), 50000u);
  // Replacing a keyframe's cloud does not grow the store.
  clouds.add(7, 7.5, voxelFilterCloud(frame.data(), 1000, 3, kVoxel, kMaxPoints));
  EXPECT_LT(clouds.bytes(), 100 * kMaxPoints * 3 * sizeof(float));
  EXPECT_EQ(clouds.stampOf(7), 7.5);
  EXPECT_TRUE(std::isnan(clouds.stampOf(100)));
  clouds.clear();
  EXPECT_EQ(clouds.bytes(), 0u);
  EXPECT_FALSE(clouds.has(7));
}
