// libFuzzer target: a PointCloud2 and a camera pose, every field from the input, through what the map
// server does with them: convert::viewXyz, convert::toIsometry, OccupancyMap::checkSensorPose
// and insertCloud. Invariants (abort on violation): an accepted view lies inside the message's data,
// insertion only throws for what the checks refuse, its counts add up, and the map still serialises.
#include <octomap_sink/occupancy_map.h>
#include <octomap_sink/ros/conversions.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}

/// Reads little pieces off the front of the input; zeros once it runs out.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  template <typename T>
  T take() {
    T value{};
    const std::size_t n = std::min<std::size_t>(sizeof(T), std::size_t(end_ - p_));
    std::memcpy(&value, p_, n);
    p_ += n;
    return value;
  }
  const std::uint8_t* rest() const { return p_; }
  std::size_t left() const { return std::size_t(end_ - p_); }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};
}  // namespace

// Input: flags (u8), then for x, y, z: offset (u32), datatype (u8), count (u8); width, height,
// point_step, row_step (u32); the pose (7 doubles: x y z qx qy qz qw); the rest is the cloud's data.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace conv = octomap_sink::convert;
  Reader in(data, size);
  const auto flags = in.take<std::uint8_t>();
  sensor_msgs::PointCloud2 cloud;
  for (const char* name : {"x", "y", "z"}) {
    sensor_msgs::PointField field;
    field.name = name;
    field.offset = in.take<std::uint32_t>();
    field.datatype = in.take<std::uint8_t>();
    field.count = in.take<std::uint8_t>();
    cloud.fields.push_back(field);
  }
  cloud.width = in.take<std::uint32_t>();
  cloud.height = in.take<std::uint32_t>();
  cloud.point_step = in.take<std::uint32_t>();
  cloud.row_step = in.take<std::uint32_t>();
  cloud.is_bigendian = (flags & 1u) != 0;
  geometry_msgs::Pose pose_msg;
  pose_msg.position.x = in.take<double>();
  pose_msg.position.y = in.take<double>();
  pose_msg.position.z = in.take<double>();
  pose_msg.orientation.x = in.take<double>();
  pose_msg.orientation.y = in.take<double>();
  pose_msg.orientation.z = in.take<double>();
  pose_msg.orientation.w = in.take<double>();
  cloud.data.assign(in.rest(), in.rest() + in.left());

  conv::CloudView view;
  if (!conv::viewXyz(cloud, view).empty()) return 0;
  if (view.count > 0) {
    // Every float insertCloud reads lies inside the data.
    const auto* begin = reinterpret_cast<const std::uint8_t*>(view.xyz);
    require(begin >= cloud.data.data());
    const std::uint64_t first = std::uint64_t(begin - cloud.data.data());
    const std::uint64_t last_float_end = first + ((view.count - 1) * view.stride_floats + 3) * sizeof(float);
    require(view.stride_floats >= 3 && last_float_end <= cloud.data.size());
  }
  Eigen::Isometry3d world_T_sensor;
  if (!conv::toIsometry(pose_msg, world_T_sensor).empty()) return 0;

  octomap_sink::MapParams params;
  const double ranges[] = {5.0, 20.0, 0.0, -1.0};  // <= 0: no limit
  params.max_range = ranges[(flags >> 1) & 3u];
  params.downsample = (flags & 8u) == 0;
  params.discretize = (flags & 16u) == 0;
  params.resolution = (flags & 32u) ? 0.05 : 0.10;
  octomap_sink::OccupancyMap map(params);
  const bool pose_ok = map.checkSensorPose(world_T_sensor).empty();
  octomap_sink::InsertStats stats;
  try {
    stats = map.insertCloud(view.xyz, view.count, view.stride_floats, world_T_sensor);
  } catch (const std::invalid_argument&) {
    require(!pose_ok && view.count > 0);  // only a refused pose may throw
    return 0;
  }
  require(pose_ok || view.count == 0);
  require(stats.points_in == view.count);
  require(stats.skipped_invalid + stats.skipped_too_close + stats.points_inserted <= stats.points_in);
  require(stats.rays_truncated <= stats.points_inserted);
  // The map is still whole: its message payload reads back.
  octomap_sink::OccupancyMap copy(params);
  require(copy.fromBinaryBytes(map.toBinaryBytes(), map.resolution()).empty());
  require(copy.leafCounts().occupied == map.leafCounts().occupied);
  return 0;
}
