// Bad input into the map core (issue 12): far points and poses, non-rotations, map files whose header
// OctoMap would misread, and what the fuzzers found. Each is refused with a reason or skipped; none
// allocates without bound, hangs or changes the map.
#include <octomap_sink/occupancy_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <unistd.h>

using octomap_sink::MapParams;
using octomap_sink::OccupancyMap;
namespace fs = std::filesystem;
namespace st = octomap_sink::test;

namespace {
st::Cloud wallSeenFrom(const Eigen::Isometry3d& camera) {
  st::Cloud cloud;
  const Eigen::Vector3d c = camera.translation();
  st::addWallX(cloud, camera, c.x() + 2.05, c.y() - 0.3, c.y() + 0.3, c.z() - 0.3, c.z() + 0.3, 0.02);
  return cloud;
}

std::string fileContent(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeFile(const fs::path& path, const std::string& content) { std::ofstream(path, std::ios::binary) << content; }
}  // namespace

// A ray of 1e30 m (and any point beyond the map's 16-bit key range) is skipped as invalid: no ray is
// cast, so nothing walks 1e31 voxels, with a range limit or without one.
TEST(MapRobustness, PointsFarOutsideTheMapAreSkippedNotCast) {
  for (const double max_range : {5.0, -1.0}) {
    MapParams params;
    params.max_range = max_range;
    OccupancyMap map(params);
    const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d(0, 0, 0.5));
    st::Cloud cloud = {
        0.0f,  0.0f,  1e30f, 1e30f, -1e30f, 1e30f, 0.0f,   0.0f,
        1e19f, 3e38f, 3e38f, 3e38f, 0.0f,   0.0f,  4000.0f};  // the last one: 4 km, just past the 3276.8 m extent
    const auto start = std::chrono::steady_clock::now();
    const octomap_sink::InsertStats stats = map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));  // generous: no hang
    EXPECT_EQ(stats.skipped_invalid, 5u);
    EXPECT_EQ(stats.points_inserted, 0u);
    EXPECT_EQ(map.leafCounts().occupied + map.leafCounts().free, 0u);
  }
}

// A sensor outside the map's extent: OctoMap would log a warning per point and cast nothing. The
// pose is refused with the reason, insertCloud throws and the map is unchanged.
TEST(MapRobustness, SensorPosesOutsideTheMapOrNotRotationsAreRefused) {
  OccupancyMap map;
  const Eigen::Isometry3d good = st::opticalPose(Eigen::Vector3d(0, 0, 0.5));
  const st::Cloud cloud = wallSeenFrom(good);
  ASSERT_EQ(map.checkSensorPose(good), "");
  map.insertCloud(cloud.data(), st::pointCount(cloud), 3, good);
  const std::vector<std::int8_t> before = map.toFullBytes();

  std::vector<Eigen::Isometry3d> bad(5, good);
  bad[0].translation().x() = 1e30;
  bad[1].translation().y() = -3300.0;  // past the 3276.7 m extent at 0.10 m
  bad[2].translation().z() = std::numeric_limits<double>::quiet_NaN();
  bad[3].linear() *= 2.0;          // a scale, not a rotation
  bad[4].linear().col(0) *= -1.0;  // a reflection
  for (const Eigen::Isometry3d& pose : bad) {
    EXPECT_NE(map.checkSensorPose(pose), "");
    EXPECT_THROW(map.insertCloud(cloud.data(), st::pointCount(cloud), 3, pose), std::invalid_argument);
  }
  EXPECT_NE(map.checkSensorPose(bad[1]).find("outside the map's extent"), std::string::npos);
  EXPECT_EQ(map.toFullBytes(), before);
  // Just inside the extent is fine.
  Eigen::Isometry3d edge = good;
  edge.translation() = Eigen::Vector3d(3270.0, -3270.0, 3270.0);
  EXPECT_EQ(map.checkSensorPose(edge), "");
}

// Found by map_file_fuzzer (oom-e0716a7b..., kept in corpus/map_file/): a map with voxels at opposite
// ends of its extent made projectedMap() allocate 65536 x 65536 cells (4 GiB), which ended the manager.
// A robot whose pose jumps 3 km does the same. Now the grid is not built beyond the cell limit.
TEST(MapRobustness, AProjectedMapBeyondTheCellLimitIsNotBuilt) {
  OccupancyMap map;
  for (const double x : {-3000.0, 3000.0}) {
    const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d(x, x, 0.5));
    const st::Cloud cloud = wallSeenFrom(camera);
    map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
  }
  const octomap_sink::ProjectedGrid grid = map.projectedMap(-1.0, 2.0);
  EXPECT_EQ(grid.width, 0u);
  EXPECT_TRUE(grid.cells.empty());
  EXPECT_NE(grid.problem.find("more than"), std::string::npos) << grid.problem;
  // The limit is the caller's: with none left, even a small map gives no grid; under the default a
  // map of a room gives its grid.
  OccupancyMap near;
  const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d(0, 0, 0.5));
  const st::Cloud cloud = wallSeenFrom(camera);
  near.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
  const octomap_sink::ProjectedGrid built = near.projectedMap(-1.0, 2.0);
  EXPECT_GT(built.width, 0u);
  EXPECT_EQ(built.problem, "");
  EXPECT_NE(near.projectedMap(-1.0, 2.0, 10).problem, "");
}

class MapFileHeaders : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "map_robustness_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    OccupancyMap map;
    const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d(0, 0, 0.5));
    const st::Cloud cloud = wallSeenFrom(camera);
    map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
    ASSERT_EQ(map.saveBt((dir_ / "good.bt").string()), "");
    ASSERT_EQ(map.saveOt((dir_ / "good.ot").string()), "");
    bt_ = fileContent(dir_ / "good.bt");
    ot_ = fileContent(dir_ / "good.ot");
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  /// load() of `content` as a file with extension `ext`; the map must be unchanged on failure.
  std::string load(const std::string& content, const std::string& ext) {
    const fs::path path = dir_ / ("input" + ext);
    writeFile(path, content);
    OccupancyMap map;
    const std::string why = map.load(path.string());
    if (!why.empty()) {
      EXPECT_EQ(map.leafCounts().occupied + map.leafCounts().free, 0u);
      EXPECT_DOUBLE_EQ(map.resolution(), 0.10);
    }
    return why;
  }
  static std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
  }
  fs::path dir_;
  std::string bt_, ot_;
};

TEST_F(MapFileHeaders, TheFilesOctoMapWritesLoad) {
  EXPECT_EQ(load(bt_, ".bt"), "");
  EXPECT_EQ(load(ot_, ".ot"), "");
}

// OctoMap's reader takes any resolution and reads its header token by token; the map server now
// parses the header itself and hands OctoMap only what it checked.
TEST_F(MapFileHeaders, BadResolutionsSizesAndTreeTypesAreRefused) {
  for (const std::string res : {"res 0", "res -0.1", "res nan", "res inf", "res 1e300", "res 0.1x", "res"}) {
    const std::string why = load(replaced(bt_, "res 0.1", res), ".bt");
    EXPECT_NE(why, "") << res;
  }
  // "res 0.1 data" on one line: OctoMap would start the tree after it, a search for a "data" line later.
  EXPECT_NE(load(replaced(bt_, "res 0.1\ndata\n", "res 0.1 data\n"), ".bt"), "");
  EXPECT_NE(load(replaced(bt_, "id OcTree", "id ColorOcTree"), ".bt"), "");
  // A ColorOcTree's nodes are 3 bytes longer than the full-stream check assumes.
  EXPECT_NE(load(replaced(ot_, "id OcTree", "id ColorOcTree"), ".ot").find("ColorOcTree"), std::string::npos);
  EXPECT_NE(load(replaced(bt_, "size ", "size 1"), ".bt"), "");  // does not match the tree
  EXPECT_NE(load(replaced(ot_, "size ", "size 1"), ".ot"), "");
  EXPECT_NE(load(replaced(bt_, "size ", "size 99999999999999999999"), ".bt"), "");
  EXPECT_NE(load(replaced(bt_, "\nid OcTree", "\nfoo bar\nid OcTree"), ".bt"), "");
  EXPECT_NE(load("# Octomap OcTree binary file\nid OcTree\nsize 1\nres 0.1\n", ".bt"), "");  // no data
}

TEST(MapRobustness, MessagePayloadsWithAbsurdResolutionsAreRefused) {
  OccupancyMap map;
  const std::vector<std::int8_t> empty;
  for (const double res :
       {0.0, -1.0, 1e-9, 1e9, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    EXPECT_NE(map.fromBinaryBytes(empty, res), "") << res;
    EXPECT_NE(map.fromFullBytes(empty, res), "") << res;
  }
  EXPECT_DOUBLE_EQ(map.resolution(), 0.10);
}

// Found by map_file_fuzzer (timeout-bcaff195..., kept in corpus/map_file/): a 36-byte binary payload of a
// few leaves 819 m wide made projectedMap() fill 8192 x 8192 cells once per leaf, 13 s under the
// sanitizers. Now such a grid is over the cell limit, and equal footprints are filled once.
TEST(MapRobustness, AFewHugeLeavesDoNotMakeTheProjectedMapSlow) {
  const std::vector<std::uint8_t> payload = {0x00, 0xc0, 0x03, 0x00, 0x03, 0x00, 0xf8, 0x00, 0x58, 0x00, 0x03, 0x00,
                                             0x03, 0x00, 0xf1, 0x00, 0x00, 0x00, 0x03, 0x00, 0x03, 0x02, 0x0f, 0x0c,
                                             0x0f, 0x00, 0x2d, 0x00, 0x00, 0x00, 0x00, 0x41, 0x00, 0x26, 0x0a, 0x00};
  OccupancyMap map;
  ASSERT_EQ(map.fromBinaryBytes(std::vector<std::int8_t>(payload.begin(), payload.end()), 0.1), "");
  const auto start = std::chrono::steady_clock::now();
  const octomap_sink::ProjectedGrid grid = map.projectedMap(-1.0, 2.0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));  // generous: no hang
  EXPECT_EQ(grid.width, 0u);
  EXPECT_NE(grid.problem.find("8192 x 8192 cells"), std::string::npos) << grid.problem;
}
