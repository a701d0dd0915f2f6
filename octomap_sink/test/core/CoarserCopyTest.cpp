#include <octomap_sink/occupancy_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <stdexcept>

using octomap_sink::OccupancyMap;
using octomap_sink::OccupiedCells;
namespace st = octomap_sink::test;

namespace {
// 10 x 10 occupied voxels (x layer 20, y and z voxels -5..4) and the free cone in front.
OccupancyMap wallMap() {
  const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d::Zero());
  st::Cloud cloud;
  st::addWallX(cloud, camera, 2.05, -0.495, 0.495, -0.495, 0.495, 0.01);
  OccupancyMap map;
  map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
  return map;
}

std::size_t totalLeaves(const OccupancyMap& map) { return map.leafCounts().occupied + map.leafCounts().free; }
}  // namespace

TEST(OccupiedCells, FullDepthListsEveryOccupiedLeaf) {
  const OccupancyMap map = wallMap();
  const std::vector<OccupiedCells> cells = map.occupiedCellsByDepth();
  ASSERT_EQ(cells.size(), 17u);
  std::size_t total = 0;
  for (unsigned d = 0; d <= 16; ++d) {
    EXPECT_EQ(cells[d].depth, d);
    EXPECT_NEAR(cells[d].size, 0.1 * double(1u << (16 - d)), 1e-9);
    total += cells[d].centres.size();
  }
  EXPECT_EQ(total, map.leafCounts().occupied);
  EXPECT_EQ(cells[16].centres.size(), 100u);
  for (const Eigen::Vector3f& c : cells[16].centres) EXPECT_NEAR(c.x(), 2.05f, 1e-5f);
}

TEST(OccupiedCells, CoarserDepthMergesNeighbours) {
  // At depth 15 the cubes are 0.2 m: y and z voxels -5..4 fall into 6 pairs each (-6/-5 ... 4/5).
  const std::vector<OccupiedCells> cells = wallMap().occupiedCellsByDepth(15);
  ASSERT_EQ(cells.size(), 16u);
  EXPECT_EQ(cells[15].centres.size(), 36u);
  EXPECT_NEAR(cells[15].size, 0.2, 1e-9);
}

TEST(OccupiedCells, DepthOutsideTheTreeIsRefused) {
  const OccupancyMap map;
  EXPECT_THROW(map.occupiedCellsByDepth(0), std::invalid_argument);
  EXPECT_THROW(map.occupiedCellsByDepth(17), std::invalid_argument);
}

TEST(CoarserCopy, HasFewerOrEqualLeaves) {
  const OccupancyMap map = wallMap();
  std::size_t previous = totalLeaves(map);
  for (unsigned depth = 16; depth >= 10; --depth) {
    const OccupancyMap coarse = map.coarserCopy(depth);
    EXPECT_LE(totalLeaves(coarse), previous) << depth;
    EXPECT_LE(coarse.toBinaryBytes().size(), map.toBinaryBytes().size()) << depth;
    EXPECT_DOUBLE_EQ(coarse.resolution(), map.resolution());
    previous = totalLeaves(coarse);
  }
}

TEST(CoarserCopy, FullDepthIsTheSameMap) {
  const OccupancyMap map = wallMap();
  const OccupancyMap copy = map.coarserCopy(16);
  EXPECT_EQ(copy.leafCounts().occupied, map.leafCounts().occupied);
  EXPECT_EQ(copy.leafCounts().free, map.leafCounts().free);
  EXPECT_EQ(copy.toFullBytes(), map.toFullBytes());
}

TEST(CoarserCopy, CutNodeIsOccupiedWhenAnyVoxelBelowIs) {
  const OccupancyMap map = wallMap();
  const OccupancyMap coarse = map.coarserCopy(15);
  EXPECT_EQ(coarse.leafCounts().occupied, 36u);
  // Its leaves agree with the depth-15 read of the original.
  EXPECT_EQ(coarse.occupiedCellsByDepth()[15].centres.size(), 36u);
  const octomap::OcTreeNode* node = coarse.tree().search(2.05, 0.05, 0.05);
  ASSERT_NE(node, nullptr);
  EXPECT_TRUE(coarse.tree().isNodeOccupied(node));
  // The source map is untouched.
  EXPECT_EQ(map.leafCounts().occupied, 100u);
}

TEST(CoarserCopy, EmptyMapAndBadDepth) {
  const OccupancyMap map;
  EXPECT_EQ(totalLeaves(map.coarserCopy(12)), 0u);
  EXPECT_THROW(map.coarserCopy(0), std::invalid_argument);
  EXPECT_THROW(map.coarserCopy(17), std::invalid_argument);
}
