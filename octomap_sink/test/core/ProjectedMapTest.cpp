#include <octomap_sink/occupancy_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using octomap_sink::OccupancyMap;
using octomap_sink::ProjectedGrid;
namespace st = octomap_sink::test;

namespace {
// A room slice seen by a camera 1 m above the floor looking along +x: floor (z = 0.05), ceiling
// (z = 2.45) and the front face of a box (x = 2.05, y in [-0.2, 0.2], z in [0.3, 0.9]).
OccupancyMap roomMap() {
  const Eigen::Isometry3d camera = st::opticalPose({0.0, 0.0, 1.0});
  st::Cloud cloud;
  st::addPlaneZ(cloud, camera, 0.05, 0.5, 3.0, -1.0, 1.0, 0.02);
  st::addPlaneZ(cloud, camera, 2.45, 0.5, 3.0, -1.0, 1.0, 0.02);
  st::addWallX(cloud, camera, 2.05, -0.195, 0.195, 0.305, 0.895, 0.01);
  OccupancyMap map;
  map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
  return map;
}

std::int8_t cellAt(const ProjectedGrid& grid, double x, double y) {
  const long ix = std::lround(std::floor((x - grid.origin_x) / grid.resolution));
  const long iy = std::lround(std::floor((y - grid.origin_y) / grid.resolution));
  EXPECT_TRUE(ix >= 0 && ix < long(grid.width) && iy >= 0 && iy < long(grid.height)) << x << " " << y;
  if (ix < 0 || ix >= long(grid.width) || iy < 0 || iy >= long(grid.height)) return -2;
  return grid.at(std::uint32_t(ix), std::uint32_t(iy));
}

std::size_t countOf(const ProjectedGrid& grid, std::int8_t value) {
  return std::size_t(std::count(grid.cells.begin(), grid.cells.end(), value));
}
}  // namespace

TEST(ProjectedMap, HeightWindowHidesFloorAndCeilingButShowsTheBox) {
  const OccupancyMap map = roomMap();
  const ProjectedGrid grid = map.projectedMap(0.2, 2.0);

  EXPECT_DOUBLE_EQ(grid.resolution, 0.10);
  ASSERT_GT(grid.width, 0u);
  ASSERT_EQ(grid.cells.size(), std::size_t(grid.width) * grid.height);
  // The grid sits on the map's voxel grid.
  EXPECT_NEAR(std::remainder(grid.origin_x, 0.1), 0.0, 1e-6);
  EXPECT_NEAR(std::remainder(grid.origin_y, 0.1), 0.0, 1e-6);

  // The box face covers 4 cells (y voxels -2..1 at x voxel 20) and nothing else is an obstacle.
  for (double y : {-0.15, -0.05, 0.05, 0.15}) EXPECT_EQ(cellAt(grid, 2.05, y), ProjectedGrid::kOccupied) << y;
  EXPECT_EQ(countOf(grid, ProjectedGrid::kOccupied), 4u);
  // The floor is seen, but only as free space above it.
  EXPECT_EQ(cellAt(grid, 1.05, 0.05), ProjectedGrid::kFree);
  EXPECT_EQ(cellAt(grid, 1.55, 0.55), ProjectedGrid::kFree);
  // Beside the camera, outside its field of view, nothing is known.
  EXPECT_EQ(cellAt(grid, 0.15, 0.65), ProjectedGrid::kUnknown);
}

TEST(ProjectedMap, WideWindowShowsFloorAsObstacle) {
  // Control for the test above: without the window the floor would block everything.
  const ProjectedGrid grid = roomMap().projectedMap(-10.0, 10.0);
  EXPECT_EQ(cellAt(grid, 1.05, 0.05), ProjectedGrid::kOccupied);
  EXPECT_EQ(cellAt(grid, 1.55, 0.55), ProjectedGrid::kOccupied);
  EXPECT_GT(countOf(grid, ProjectedGrid::kOccupied), 400u);
}

TEST(ProjectedMap, WindowBetweenVoxelCentresIsEmpty) {
  // Voxel centres are at z = 0.15 and 0.25; nothing lies in [0.21, 0.24].
  const ProjectedGrid grid = roomMap().projectedMap(0.21, 0.24);
  EXPECT_EQ(grid.width, 0u);
  EXPECT_EQ(grid.height, 0u);
  EXPECT_TRUE(grid.cells.empty());
}

TEST(ProjectedMap, WindowEdgeOnAVoxelCentreCounts) {
  // The box's lowest voxel layer has its centre at z = 0.35.
  const ProjectedGrid grid = roomMap().projectedMap(0.35, 0.35);
  EXPECT_EQ(cellAt(grid, 2.05, 0.05), ProjectedGrid::kOccupied);
}

TEST(ProjectedMap, EmptyMapGivesEmptyGrid) {
  const ProjectedGrid grid = OccupancyMap().projectedMap(0.0, 2.0);
  EXPECT_EQ(grid.width, 0u);
  EXPECT_TRUE(grid.cells.empty());
  EXPECT_DOUBLE_EQ(grid.resolution, 0.10);
}
