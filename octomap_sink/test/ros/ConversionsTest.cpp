#include <octomap_sink/ros/conversions.h>

#include "../core/synthetic_scenes.h"

#include <gtest/gtest.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <cmath>
#include <cstring>
#include <limits>

using octomap_sink::OccupancyMap;
using octomap_sink::ProjectedGrid;
namespace conv = octomap_sink::convert;
namespace st = octomap_sink::test;

namespace {
sensor_msgs::PointField field(const std::string& name, std::uint32_t offset,
                              std::uint8_t datatype = sensor_msgs::PointField::FLOAT32) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

// Organised cloud of width x height points with fields x y z and a padding float (point_step 16,
// as PCL's PointXYZ has), filled from packed x y z floats.
sensor_msgs::PointCloud2 makeCloud(const st::Cloud& xyz, std::uint32_t width, std::uint32_t height) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = "camera_depth_optical_frame";
  cloud.width = width;
  cloud.height = height;
  cloud.fields = {field("x", 0), field("y", 4), field("z", 8)};
  cloud.point_step = 16;
  cloud.row_step = cloud.point_step * width;
  cloud.is_dense = false;
  cloud.data.assign(std::size_t(cloud.row_step) * height, 0);
  for (std::size_t i = 0; i < std::size_t(width) * height; ++i)
    std::memcpy(cloud.data.data() + i * cloud.point_step, xyz.data() + 3 * i, 12);
  return cloud;
}

// The wall of the core tests: 100 x 100 points on x = 2.05 m seen from the origin.
st::Cloud wall() {
  st::Cloud cloud;
  st::addWallX(cloud, st::opticalPose(Eigen::Vector3d::Zero()), 2.05, -0.495, 0.495, -0.495, 0.495, 0.01);
  return cloud;
}
}  // namespace

TEST(Conversions, ViewPointsIntoTheMessageWithItsStride) {
  const st::Cloud xyz = wall();
  const sensor_msgs::PointCloud2 cloud = makeCloud(xyz, 100, 100);
  conv::CloudView view;
  ASSERT_EQ(conv::viewXyz(cloud, view), "");
  EXPECT_EQ(static_cast<const void*>(view.xyz), static_cast<const void*>(cloud.data.data()));
  EXPECT_EQ(view.count, 10000u);
  EXPECT_EQ(view.stride_floats, 4u);

  // Inserting through the view gives the map the packed cloud gives.
  const Eigen::Isometry3d pose = st::opticalPose(Eigen::Vector3d::Zero());
  OccupancyMap from_view, from_packed;
  from_view.insertCloud(view.xyz, view.count, view.stride_floats, pose);
  from_packed.insertCloud(xyz.data(), st::pointCount(xyz), 3, pose);
  EXPECT_EQ(from_view.toFullBytes(), from_packed.toFullBytes());
  EXPECT_EQ(from_view.leafCounts().occupied, 100u);
}

TEST(Conversions, ViewFollowsTheXOffset) {
  // x y z after a leading float (e.g. an intensity first).
  sensor_msgs::PointCloud2 cloud = makeCloud(st::Cloud{1.f, 2.f, 3.f}, 1, 1);
  cloud.fields = {field("intensity", 0), field("x", 4), field("y", 8), field("z", 12)};
  conv::CloudView view;
  ASSERT_EQ(conv::viewXyz(cloud, view), "");
  EXPECT_EQ(reinterpret_cast<const std::uint8_t*>(view.xyz), cloud.data.data() + 4);
}

TEST(Conversions, BadCloudsAreRefusedWithAReason) {
  const sensor_msgs::PointCloud2 good = makeCloud(wall(), 100, 100);
  conv::CloudView view;

  auto refused = [&](const sensor_msgs::PointCloud2& cloud) {
    conv::CloudView v;
    const std::string why = conv::viewXyz(cloud, v);
    EXPECT_EQ(v.xyz, nullptr) << why;
    return !why.empty();
  };

  sensor_msgs::PointCloud2 c = good;
  c.fields.pop_back();  // no z
  EXPECT_TRUE(refused(c));

  c = good;
  c.fields[1].datatype = sensor_msgs::PointField::FLOAT64;
  EXPECT_TRUE(refused(c));

  c = good;
  c.fields[2].offset = 12;  // z not right after y
  EXPECT_TRUE(refused(c));

  c = good;
  c.point_step = 10;
  c.row_step = 10 * c.width;
  EXPECT_TRUE(refused(c));

  c = good;
  c.row_step += 4;  // padded rows
  c.data.resize(std::size_t(c.row_step) * c.height);
  EXPECT_TRUE(refused(c));

  c = good;
  c.data.resize(c.data.size() - 1);
  EXPECT_TRUE(refused(c));

  c = good;
  c.is_bigendian = true;
  EXPECT_TRUE(refused(c));

  c = good;
  c.fields[0].count = 0;
  EXPECT_TRUE(refused(c));

  // An empty cloud is fine and inserts nothing.
  c = good;
  c.width = c.height = 0;
  c.row_step = 0;
  c.data.clear();
  ASSERT_EQ(conv::viewXyz(c, view), "");
  EXPECT_EQ(view.count, 0u);
}

// Offsets and steps near 2^32: in 32-bit arithmetic x at 0xfffffffc makes y = x + 4 = 0 and
// z = x + 8 = 4 look consecutive and point_step 16 look large enough, and the view started 4 GiB
// past the data (what the map server did before). Checked in 64 bits, each is refused.
TEST(Conversions, OffsetsThatWrapThirtyTwoBitArithmeticAreRefused) {
  const sensor_msgs::PointCloud2 good = makeCloud(wall(), 100, 100);
  auto refused = [&](const sensor_msgs::PointCloud2& cloud) {
    conv::CloudView v;
    const std::string why = conv::viewXyz(cloud, v);
    EXPECT_EQ(v.xyz, nullptr) << why;
    return !why.empty();
  };
  sensor_msgs::PointCloud2 c = good;
  c.fields = {field("x", 0xfffffffcu), field("y", 0), field("z", 4)};
  EXPECT_TRUE(refused(c));
  c.fields = {field("x", 0xfffffff4u), field("y", 0xfffffff8u), field("z", 0xfffffffcu)};
  EXPECT_TRUE(refused(c));  // consecutive, but point_step 16 < x + 12 (which wraps to 0 in 32 bits)
  c = good;
  c.point_step = 0xfffffff0u;
  c.row_step = 0;  // width x point_step wraps to 0xfffff9c0 x ... in 32 bits
  EXPECT_TRUE(refused(c));
  c = good;
  c.width = 0x40000000u;  // width x point_step = 2^34: wraps to 0 in 32 bits
  c.height = 1;
  c.row_step = 0;
  EXPECT_TRUE(refused(c));
  c.row_step = 0xffffffffu;
  EXPECT_TRUE(refused(c));
  c = good;
  c.height = 0xffffffffu;  // (height - 1) x row_step needs 64 bits
  EXPECT_TRUE(refused(c));
  // No points, no data, x far out: fine, and no pointer is made past the (absent) data.
  c = good;
  c.fields = {field("x", 0xfffffff0u), field("y", 0xfffffff4u), field("z", 0xfffffff8u)};
  c.point_step = 0xfffffffcu;
  c.width = c.height = 0;
  c.row_step = 0;
  c.data.clear();
  conv::CloudView empty;
  ASSERT_EQ(conv::viewXyz(c, empty), "");
  EXPECT_EQ(empty.xyz, nullptr);
  EXPECT_EQ(empty.count, 0u);
}

TEST(Conversions, PoseIsNormalisedAndNonFinitePosesAreRefused) {
  geometry_msgs::Pose msg;
  msg.position.x = 1.0;
  msg.position.y = 2.0;
  msg.position.z = 3.0;
  msg.orientation.z = 1.005;  // 180 deg about z, rounded by its publisher: within the tolerance
  Eigen::Isometry3d pose;
  ASSERT_EQ(conv::toIsometry(msg, pose), "");
  EXPECT_TRUE(pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE((pose.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitX(), 1e-12));

  const Eigen::Isometry3d before = pose;
  geometry_msgs::Pose bad = msg;
  bad.position.y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(conv::toIsometry(bad, pose), "");
  bad = msg;
  bad.orientation.z = std::numeric_limits<double>::infinity();
  EXPECT_NE(conv::toIsometry(bad, pose), "");
  bad = msg;
  bad.orientation.z = 0.0;  // all four zero
  EXPECT_NE(conv::toIsometry(bad, pose), "");
  bad = msg;
  bad.orientation.z = 2.0;  // far from unit length: not a rotation, not made into one
  EXPECT_NE(conv::toIsometry(bad, pose).find("norm 2"), std::string::npos);
  bad.orientation.z = 0.9;
  EXPECT_NE(conv::toIsometry(bad, pose), "");
  EXPECT_TRUE(pose.isApprox(before));
}

TEST(Conversions, OctomapMessagesCarryTheMapAndReadBack) {
  OccupancyMap map;
  const st::Cloud xyz = wall();
  map.insertCloud(xyz.data(), st::pointCount(xyz), 3, st::opticalPose(Eigen::Vector3d::Zero()));
  std_msgs::Header header;
  header.frame_id = "odom";
  header.stamp = ros::Time(12, 5);

  const kinect_vo_msgs::OctomapPtr binary = conv::toOctomapMsg(map, true, header);
  EXPECT_EQ(binary->header.frame_id, "odom");
  EXPECT_EQ(binary->header.stamp, ros::Time(12, 5));
  EXPECT_TRUE(binary->binary);
  EXPECT_EQ(binary->id, "OcTree");
  EXPECT_DOUBLE_EQ(binary->resolution, 0.10);
  EXPECT_EQ(binary->data, map.toBinaryBytes());
  OccupancyMap reread;
  ASSERT_EQ(reread.fromBinaryBytes(binary->data, binary->resolution), "");
  EXPECT_EQ(reread.leafCounts().occupied, map.leafCounts().occupied);

  const kinect_vo_msgs::OctomapPtr full = conv::toOctomapMsg(map, false, header);
  EXPECT_FALSE(full->binary);
  EXPECT_EQ(full->data, map.toFullBytes());
}

TEST(Conversions, GridKeepsLayoutAndValues) {
  ProjectedGrid grid;
  grid.resolution = 0.1;
  grid.origin_x = -1.0;
  grid.origin_y = 2.0;
  grid.width = 3;
  grid.height = 2;
  grid.cells = {-1, 0, 100, 100, 0, -1};
  std_msgs::Header header;
  header.frame_id = "map";
  const nav_msgs::OccupancyGridPtr msg = conv::toOccupancyGrid(std::move(grid), header, 0.5);
  EXPECT_EQ(msg->header.frame_id, "map");
  EXPECT_FLOAT_EQ(msg->info.resolution, 0.1f);
  EXPECT_EQ(msg->info.width, 3u);
  EXPECT_EQ(msg->info.height, 2u);
  EXPECT_DOUBLE_EQ(msg->info.origin.position.x, -1.0);
  EXPECT_DOUBLE_EQ(msg->info.origin.position.y, 2.0);
  EXPECT_DOUBLE_EQ(msg->info.origin.position.z, 0.5);
  EXPECT_DOUBLE_EQ(msg->info.origin.orientation.w, 1.0);
  EXPECT_EQ(msg->data, (std::vector<std::int8_t>{-1, 0, 100, 100, 0, -1}));
}

TEST(Conversions, HeightColourRunsFromBlueToRed) {
  const std_msgs::ColorRGBA low = conv::heightColour(0.0, 0.0, 2.0);
  const std_msgs::ColorRGBA mid = conv::heightColour(1.0, 0.0, 2.0);
  const std_msgs::ColorRGBA high = conv::heightColour(5.0, 0.0, 2.0);  // clamped
  EXPECT_FLOAT_EQ(low.b, 1.0f);
  EXPECT_FLOAT_EQ(low.r, 0.0f);
  EXPECT_FLOAT_EQ(mid.g, 1.0f);
  EXPECT_FLOAT_EQ(high.r, 1.0f);
  EXPECT_FLOAT_EQ(high.g, 0.0f);
  EXPECT_FLOAT_EQ(high.b, 0.0f);
  for (const auto& c : {low, mid, high}) EXPECT_FLOAT_EQ(c.a, 1.0f);
  // A flat map (one height) gets one colour, not a division by zero.
  const std_msgs::ColorRGBA flat = conv::heightColour(1.0, 1.0, 1.0);
  EXPECT_TRUE(std::isfinite(flat.r) && std::isfinite(flat.g) && std::isfinite(flat.b));
}

TEST(Conversions, OneCubeListPerDepthAndDeletesForEmptyDepths) {
  OccupancyMap map;
  const st::Cloud xyz = wall();
  map.insertCloud(xyz.data(), st::pointCount(xyz), 3, st::opticalPose(Eigen::Vector3d::Zero()));
  std_msgs::Header header;
  header.frame_id = "odom";
  const auto by_depth = map.occupiedCellsByDepth();
  const visualization_msgs::MarkerArrayPtr array = conv::toMarkerArray(by_depth, header);
  ASSERT_EQ(array->markers.size(), 17u);
  std::size_t cubes = 0;
  for (std::size_t d = 0; d < array->markers.size(); ++d) {
    const visualization_msgs::Marker& m = array->markers[d];
    EXPECT_EQ(m.id, int(d));
    EXPECT_EQ(m.ns, "occupied_cells");
    EXPECT_EQ(m.header.frame_id, "odom");
    EXPECT_EQ(m.type, visualization_msgs::Marker::CUBE_LIST);
    if (by_depth[d].centres.empty()) {
      EXPECT_EQ(m.action, visualization_msgs::Marker::DELETE);
      continue;
    }
    EXPECT_EQ(m.action, visualization_msgs::Marker::ADD);
    EXPECT_DOUBLE_EQ(m.scale.x, by_depth[d].size);
    EXPECT_EQ(m.points.size(), by_depth[d].centres.size());
    EXPECT_EQ(m.colors.size(), m.points.size());
    cubes += m.points.size();
  }
  EXPECT_EQ(cubes, map.leafCounts().occupied);
  // The wall spans z -0.5..0.5 m: its lowest cubes are blue, its highest red.
  const visualization_msgs::Marker& leaves = array->markers[16];
  for (std::size_t k = 0; k < leaves.points.size(); ++k) {
    if (leaves.points[k].z < -0.4) EXPECT_FLOAT_EQ(leaves.colors[k].b, 1.0f);
    if (leaves.points[k].z > 0.4) EXPECT_FLOAT_EQ(leaves.colors[k].r, 1.0f);
  }
}

TEST(Conversions, FrameIdsLoseTheirLeadingSlashes) {
  EXPECT_EQ(conv::normaliseFrameId("/odom"), "odom");
  EXPECT_EQ(conv::normaliseFrameId("//map"), "map");
  EXPECT_EQ(conv::normaliseFrameId("camera_rgb_optical_frame"), "camera_rgb_optical_frame");
  EXPECT_EQ(conv::normaliseFrameId("/"), "");
  EXPECT_EQ(conv::normaliseFrameId(""), "");
}

// A cloud laid out and filled by sensor_msgs' own PointCloud2Modifier and iterators (x y z with a
// padding float, and x y z rgb) is seen by the view point for point as the iterators read it.
TEST(Conversions, ViewAgreesWithThePointCloud2Iterators) {
  for (const char* layout : {"xyz", "xyzrgb"}) {
    sensor_msgs::PointCloud2 cloud;
    sensor_msgs::PointCloud2Modifier modifier(cloud);
    modifier.setPointCloud2FieldsByString(std::string(layout) == "xyz" ? 1 : 2, "xyz", "rgb");
    modifier.resize(7 * 5);
    cloud.width = 7;
    cloud.height = 5;
    cloud.row_step = cloud.width * cloud.point_step;
    float value = 0.25f;
    for (sensor_msgs::PointCloud2Iterator<float> it(cloud, "x"); it != it.end(); ++it, value += 1.0f) {
      it[0] = value;
      it[1] = -value;
      it[2] = 2.0f * value;
    }
    conv::CloudView view;
    ASSERT_EQ(conv::viewXyz(cloud, view), "") << layout;
    ASSERT_EQ(view.count, 35u);
    EXPECT_EQ(view.stride_floats, cloud.point_step / 4u);
    std::size_t i = 0;
    for (sensor_msgs::PointCloud2ConstIterator<float> it(cloud, "x"); it != it.end(); ++it, ++i) {
      const float* p = view.xyz + i * view.stride_floats;
      EXPECT_EQ(p[0], it[0]);
      EXPECT_EQ(p[1], it[1]);
      EXPECT_EQ(p[2], it[2]);
    }
    EXPECT_EQ(i, 35u);
  }
}

TEST(Conversions, KeyframeGraphBecomesKeyframePosesOrIsRefused) {
  kinect_vo_msgs::KeyframeGraph msg;
  msg.header.frame_id = "map";
  msg.revision = 3;
  msg.ids = {2, 5};
  msg.stamps = {10.0, 10.5};
  geometry_msgs::Pose pose;
  pose.orientation.w = 1.0;
  pose.position.x = 1.5;
  msg.poses = {pose, pose};
  msg.poses[1].orientation.w = 0.0;
  msg.poses[1].orientation.z = 1.0;  // half a turn about z
  msg.correction.orientation.w = 1.0;
  msg.correction.position.y = 0.25;

  octomap_sink::KeyframePoses graph;
  ASSERT_EQ(conv::toKeyframePoses(msg, graph), "");
  EXPECT_EQ(graph.revision, 3u);
  ASSERT_EQ(graph.ids.size(), 2u);
  EXPECT_EQ(graph.ids[1], 5);
  EXPECT_EQ(graph.stamps[1], 10.5);
  EXPECT_DOUBLE_EQ(graph.poses[0].translation().x(), 1.5);
  EXPECT_NEAR(graph.poses[1].linear()(0, 0), -1.0, 1e-12);
  EXPECT_DOUBLE_EQ(graph.map_T_fixed.translation().y(), 0.25);
  // Through toIsometry, as a vo/camera_pose: the same bits.
  Eigen::Isometry3d direct;
  ASSERT_EQ(conv::toIsometry(msg.poses[1], direct), "");
  EXPECT_EQ(direct.matrix(), graph.poses[1].matrix());

  const octomap_sink::KeyframePoses before = graph;
  auto refused = [&](kinect_vo_msgs::KeyframeGraph bad, const std::string& reason) {
    const std::string why = conv::toKeyframePoses(bad, graph);
    EXPECT_NE(why.find(reason), std::string::npos) << why;
    EXPECT_EQ(graph.revision, before.revision) << "untouched on failure";
    EXPECT_EQ(graph.ids, before.ids);
  };
  kinect_vo_msgs::KeyframeGraph bad = msg;
  bad.stamps.pop_back();
  refused(bad, "lengths disagree");
  bad = msg;
  bad.poses.push_back(pose);
  refused(bad, "lengths disagree");
  bad = msg;
  bad.revision = 4;
  bad.poses[0].position.z = std::numeric_limits<double>::quiet_NaN();
  refused(bad, "non-finite");
  bad = msg;
  bad.revision = 4;
  bad.ids = {5, 2};
  refused(bad, "ascending");
  bad = msg;
  bad.revision = 4;
  bad.correction.orientation.w = 0.0;
  refused(bad, "correction");
}
