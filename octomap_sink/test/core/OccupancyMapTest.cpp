#include <octomap_sink/occupancy_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>

using octomap_sink::InsertStats;
using octomap_sink::MapParams;
using octomap_sink::OccupancyMap;
namespace st = octomap_sink::test;

namespace {
// A camera at the origin looking along +x at a 1 m x 1 m wall 2.05 m away: 100 x 100 points that
// fill the voxel layer x in [2.0, 2.1], 10 x 10 voxels of it (points stay 5 mm off voxel faces).
constexpr double kWallX = 2.05;
constexpr std::size_t kWallPoints = 100 * 100;
constexpr std::size_t kWallVoxels = 10 * 10;
const Eigen::Isometry3d kCamera = st::opticalPose(Eigen::Vector3d::Zero());

st::Cloud wallCloud(double x = kWallX, const Eigen::Isometry3d& pose = kCamera) {
  st::Cloud cloud;
  st::addWallX(cloud, pose, x, -0.495, 0.495, -0.495, 0.495, 0.01);
  return cloud;
}

InsertStats insert(OccupancyMap& map, const st::Cloud& cloud, const Eigen::Isometry3d& pose = kCamera) {
  return map.insertCloud(cloud.data(), st::pointCount(cloud), 3, pose);
}

bool occupiedAt(const OccupancyMap& map, double x, double y, double z) {
  const octomap::OcTreeNode* node = map.tree().search(x, y, z);
  return node != nullptr && map.tree().isNodeOccupied(node);
}

bool freeAt(const OccupancyMap& map, double x, double y, double z) {
  const octomap::OcTreeNode* node = map.tree().search(x, y, z);
  return node != nullptr && !map.tree().isNodeOccupied(node);
}

bool unknownAt(const OccupancyMap& map, double x, double y, double z) { return map.tree().search(x, y, z) == nullptr; }
}  // namespace

TEST(OccupancyMap, WallIsOccupiedAtItsDistanceAndFreeInFront) {
  OccupancyMap map;
  const InsertStats stats = insert(map, wallCloud());
  EXPECT_EQ(stats.points_in, kWallPoints);
  EXPECT_EQ(stats.skipped_invalid, 0u);
  EXPECT_EQ(stats.skipped_too_close, 0u);
  EXPECT_EQ(stats.rays_truncated, 0u);

  for (double y : {-0.45, 0.05, 0.45})
    for (double z : {-0.45, 0.05, 0.45}) {
      EXPECT_TRUE(occupiedAt(map, kWallX, y, z)) << y << " " << z;
      EXPECT_TRUE(freeAt(map, 1.0, y * 0.5, z * 0.5)) << y << " " << z;
      EXPECT_TRUE(freeAt(map, 1.95, y, z)) << y << " " << z;
      EXPECT_TRUE(unknownAt(map, 2.5, y, z)) << y << " " << z;
    }
  EXPECT_EQ(map.leafCounts().occupied, kWallVoxels);
  EXPECT_GT(map.leafCounts().free, 0u);
  EXPECT_GT(map.memoryUsage(), 0u);

  const Eigen::AlignedBox3d box = map.occupiedBounds();
  ASSERT_FALSE(box.isEmpty());
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d(2.0, -0.5, -0.5), 1e-5)) << box.min().transpose();
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(2.1, 0.5, 0.5), 1e-5)) << box.max().transpose();
}

TEST(OccupancyMap, DownsamplingKeepsOnePointPerVoxel) {
  OccupancyMap map;
  EXPECT_EQ(insert(map, wallCloud()).points_inserted, kWallVoxels);

  MapParams every_point;
  every_point.downsample = false;
  OccupancyMap dense(every_point);
  EXPECT_EQ(insert(dense, wallCloud()).points_inserted, kWallPoints);
  // Same voxels either way, as the endpoints share the map's grid.
  EXPECT_EQ(dense.leafCounts().occupied, map.leafCounts().occupied);
}

TEST(OccupancyMap, WithoutDiscretisationTheWallLandsInTheSameVoxels) {
  MapParams exact;
  exact.discretize = false;
  OccupancyMap map(exact);
  insert(map, wallCloud());
  EXPECT_EQ(map.leafCounts().occupied, kWallVoxels);
  EXPECT_TRUE(occupiedAt(map, kWallX, 0.05, 0.05));
  EXPECT_TRUE(freeAt(map, 1.0, 0.05, 0.05));
}

TEST(OccupancyMap, InvalidAndNearPointsAreSkippedAndCounted) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  st::Cloud cloud = wallCloud();
  const float bad[][3] = {{nan, 0, 1}, {0, nan, 1}, {0, 0, nan}, {inf, 0, 1}, {0, -inf, 1}, {0, 0, 0}, {0.5f, 0.5f, 0}};
  for (const auto& p : bad) cloud.insert(cloud.end(), p, p + 3);
  const float near[][3] = {{0, 0, 0.1f}, {0.2f, 0, 0.2f}};  // < 0.3 m from the camera
  for (const auto& p : near) cloud.insert(cloud.end(), p, p + 3);

  OccupancyMap map;
  const InsertStats stats = insert(map, cloud);
  EXPECT_EQ(stats.points_in, kWallPoints + 9);
  EXPECT_EQ(stats.skipped_invalid, 7u);
  EXPECT_EQ(stats.skipped_too_close, 2u);
  EXPECT_EQ(stats.points_inserted, kWallVoxels);
  EXPECT_EQ(map.leafCounts().occupied, kWallVoxels);
}

TEST(OccupancyMap, StrideSkipsPadding) {
  const st::Cloud packed = wallCloud();
  // 4 is PCL's PointXYZ (x y z pad); 8 a PointCloud2 with more fields; 5 an odd layout.
  for (std::size_t stride : {4u, 5u, 8u}) {
    std::vector<float> padded;
    for (std::size_t i = 0; i < st::pointCount(packed); ++i) {
      padded.insert(padded.end(), packed.begin() + 3 * i, packed.begin() + 3 * i + 3);
      padded.insert(padded.end(), stride - 3, std::numeric_limits<float>::quiet_NaN());
    }
    OccupancyMap map;
    const InsertStats stats = map.insertCloud(padded.data(), st::pointCount(packed), stride, kCamera);
    EXPECT_EQ(stats.skipped_invalid, 0u) << stride;
    EXPECT_EQ(stats.points_inserted, kWallVoxels) << stride;
    EXPECT_TRUE(occupiedAt(map, kWallX, 0.05, 0.05)) << stride;
  }
}

TEST(OccupancyMap, VoxelKeysAgreeWithOctomapAnywhere) {
  // Scattered points around an off-origin camera, in negative and positive coordinates, so the
  // fast floor of the key pass is checked against OctoMap's own coordToKey.
  MapParams params;
  params.max_range = -1.0;  // every point is a hit
  params.min_range = 0.0;
  OccupancyMap map(params);
  const Eigen::Isometry3d pose = st::opticalPose({-3.31, 7.77, -1.23}, 0.7);
  std::srand(7);
  auto uniform = [](double lo, double hi) { return lo + (hi - lo) * (std::rand() / double(RAND_MAX)); };
  st::Cloud cloud;
  octomap::KeySet expected;
  const double res = map.resolution();
  while (st::pointCount(cloud) < 2000) {
    const Eigen::Vector3d p(uniform(-8, 8), uniform(-8, 8), uniform(-8, 8));
    // Points within 1 mm of a voxel face could fall either side after the frame change.
    const Eigen::Vector3d cell = p / res;
    if (((cell.array() - cell.array().floor()).min(cell.array().ceil() - cell.array())).minCoeff() < 0.01) continue;
    st::addWorldPoint(cloud, pose, p);
    expected.insert(map.tree().coordToKey(p.x(), p.y(), p.z()));
  }
  const InsertStats stats = insert(map, cloud, pose);
  EXPECT_EQ(stats.skipped_invalid + stats.skipped_too_close, 0u);
  EXPECT_EQ(stats.points_inserted, expected.size());
  std::size_t occupied = 0;
  for (const octomap::OcTreeKey& key : expected) {
    const octomap::OcTreeNode* node = map.tree().search(key);
    occupied += node != nullptr && map.tree().isNodeOccupied(node);
  }
  EXPECT_EQ(occupied, expected.size());
}

TEST(OccupancyMap, RaysBeyondMaxRangeOnlyClearSpace) {
  OccupancyMap map;  // max_range 5 m
  const InsertStats stats = insert(map, wallCloud(6.05));
  EXPECT_EQ(stats.rays_truncated, stats.points_inserted);
  EXPECT_EQ(map.leafCounts().occupied, 0u);
  EXPECT_TRUE(map.occupiedBounds().isEmpty());
  EXPECT_TRUE(freeAt(map, 4.5, 0.05, 0.05));
  EXPECT_TRUE(unknownAt(map, 5.5, 0.05, 0.05));
  EXPECT_TRUE(unknownAt(map, 6.05, 0.05, 0.05));
}

TEST(OccupancyMap, PoseMovesTheCloudIntoTheMapFrame) {
  // Camera at (1, 2, 0.5) turned 90 deg left: it looks along +y, the wall ends up at y = 4.05.
  const Eigen::Isometry3d pose = st::opticalPose({1.0, 2.0, 0.5}, M_PI / 2);
  st::Cloud cloud;
  st::addWorldPoint(cloud, pose, {1.05, 4.05, 0.45});
  st::addWorldPoint(cloud, pose, {0.55, 4.05, 0.95});
  OccupancyMap map;
  EXPECT_EQ(insert(map, cloud, pose).points_inserted, 2u);
  EXPECT_TRUE(occupiedAt(map, 1.05, 4.05, 0.45));
  EXPECT_TRUE(occupiedAt(map, 0.55, 4.05, 0.95));
  EXPECT_TRUE(freeAt(map, 1.05, 3.05, 0.45));
  EXPECT_EQ(map.leafCounts().occupied, 2u);
}

TEST(OccupancyMap, RepeatedMissesClearAnOldHit) {
  OccupancyMap map;
  insert(map, wallCloud());
  ASSERT_TRUE(occupiedAt(map, kWallX, 0.05, 0.05));
  // The wall is gone and the camera now sees 3 m further: rays cross the old wall voxels.
  for (int i = 0; i < 5; ++i) insert(map, wallCloud(4.05));
  EXPECT_TRUE(freeAt(map, kWallX, 0.05, 0.05));
  EXPECT_TRUE(occupiedAt(map, 4.05, 0.05, 0.05));
}

TEST(OccupancyMap, EmptyCloudAndReset) {
  OccupancyMap map;
  const InsertStats none = map.insertCloud(nullptr, 0, 3, kCamera);
  EXPECT_EQ(none.points_in, 0u);
  EXPECT_EQ(map.leafCounts().occupied + map.leafCounts().free, 0u);

  insert(map, wallCloud());
  ASSERT_GT(map.leafCounts().occupied, 0u);
  map.reset();
  EXPECT_EQ(map.leafCounts().occupied, 0u);
  EXPECT_EQ(map.leafCounts().free, 0u);
  EXPECT_TRUE(map.occupiedBounds().isEmpty());
  EXPECT_DOUBLE_EQ(map.resolution(), 0.10);
  // Still usable after the reset.
  insert(map, wallCloud());
  EXPECT_EQ(map.leafCounts().occupied, kWallVoxels);
}

TEST(OccupancyMap, NewProbabilitiesApplyToLaterClouds) {
  OccupancyMap map;
  insert(map, wallCloud());
  const float first_hit = map.tree().search(kWallX, 0.05, 0.05)->getLogOdds();
  EXPECT_NEAR(first_hit, octomap::logodds(0.7), 1e-5);

  ASSERT_EQ(map.setProbabilities(0.9, 0.2), "");
  EXPECT_DOUBLE_EQ(map.params().prob_hit, 0.9);
  EXPECT_DOUBLE_EQ(map.params().prob_miss, 0.2);
  // The voxel keeps what it had and the next hit adds the new log-odds.
  EXPECT_FLOAT_EQ(map.tree().search(kWallX, 0.05, 0.05)->getLogOdds(), first_hit);
  insert(map, wallCloud());
  EXPECT_NEAR(map.tree().search(kWallX, 0.05, 0.05)->getLogOdds(), octomap::logodds(0.7) + octomap::logodds(0.9), 1e-5);

  // Out of range: refused, nothing changes.
  EXPECT_NE(map.setProbabilities(0.4, 0.2), "");
  EXPECT_NE(map.setProbabilities(0.9, 0.6), "");
  EXPECT_DOUBLE_EQ(map.params().prob_hit, 0.9);
  EXPECT_DOUBLE_EQ(map.params().prob_miss, 0.2);
  EXPECT_NEAR(map.tree().getProbHit(), 0.9, 1e-6);
}

TEST(OccupancyMap, OccupiedVoxelsCountWhatPrunedLeavesCover) {
  OccupancyMap map;
  insert(map, wallCloud());
  // Unpruned: one leaf per voxel.
  EXPECT_EQ(map.leafCounts().occupied_voxels, kWallVoxels);
  // Cut at depth 15 each leaf stands for 2 x 2 x 2 voxels.
  const OccupancyMap coarse = map.coarserCopy(15);
  EXPECT_EQ(coarse.leafCounts().occupied_voxels, coarse.leafCounts().occupied * 8);
}

TEST(OccupancyMap, BadStrideIsRefused) {
  const st::Cloud cloud = wallCloud();
  OccupancyMap map;
  EXPECT_THROW(map.insertCloud(cloud.data(), 1, 2, kCamera), std::invalid_argument);
}

TEST(OccupancyMap, CopyIsIndependent) {
  OccupancyMap map;
  insert(map, wallCloud());
  OccupancyMap copy(map);
  map.reset();
  EXPECT_EQ(copy.leafCounts().occupied, kWallVoxels);
  EXPECT_EQ(map.leafCounts().occupied, 0u);
}
