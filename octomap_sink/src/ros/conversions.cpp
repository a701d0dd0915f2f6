#include <octomap_sink/ros/conversions.h>

#include <sensor_msgs/PointField.h>

#include <boost/make_shared.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

namespace octomap_sink::convert {
namespace {
const sensor_msgs::PointField* findField(const sensor_msgs::PointCloud2& cloud, const char* name) {
  for (const sensor_msgs::PointField& field : cloud.fields) {
    if (field.name == name) return &field;
  }
  return nullptr;
}

bool hostIsBigEndian() {
  const std::uint16_t probe = 1;
  return *reinterpret_cast<const std::uint8_t*>(&probe) == 0;
}
}  // namespace

std::string normaliseFrameId(const std::string& frame_id) {
  const std::size_t first = frame_id.find_first_not_of('/');
  return first == std::string::npos ? std::string() : frame_id.substr(first);
}

std::string viewXyz(const sensor_msgs::PointCloud2& cloud, CloudView& view) {
  const sensor_msgs::PointField* x = findField(cloud, "x");
  const sensor_msgs::PointField* y = findField(cloud, "y");
  const sensor_msgs::PointField* z = findField(cloud, "z");
  if (x == nullptr || y == nullptr || z == nullptr) {
    std::string missing;
    for (const auto& [name, found] : {std::pair{"x", x}, std::pair{"y", y}, std::pair{"z", z}})
      missing += found == nullptr ? std::string(missing.empty() ? "" : ", ") + name : "";
    return "the cloud has no field " + missing + " (x, y, z float32 needed)";
  }
  for (const sensor_msgs::PointField* field : {x, y, z}) {
    if (field->datatype != sensor_msgs::PointField::FLOAT32)
      return "cloud field " + field->name + " is not float32 (datatype " + std::to_string(int(field->datatype)) + ")";
  }
  for (const sensor_msgs::PointField* field : {x, y, z}) {
    if (field->count != 1)
      return "cloud field " + field->name + " has count " + std::to_string(field->count) + ", 1 expected";
  }
  // Every size, step and offset in 64 bits: offsets near 2^32 must not wrap around to look valid
  // (x at 0xfffffffc would pass "y == x + 4" in 32-bit arithmetic and read 4 GiB past the data).
  const std::uint64_t x_offset = x->offset, y_offset = y->offset, z_offset = z->offset;
  const std::uint64_t point_step = cloud.point_step, row_step = cloud.row_step;
  const std::uint64_t width = cloud.width, height = cloud.height;
  std::ostringstream why;
  if (x_offset % 4 != 0 || y_offset != x_offset + 4 || z_offset != x_offset + 8) {
    why << "cloud fields x, y, z are not consecutive floats (offsets " << x_offset << ", " << y_offset << ", "
        << z_offset << ")";
    return why.str();
  }
  if (point_step % 4 != 0 || point_step < x_offset + 12) {
    why << "cloud point_step " << point_step << " is not a multiple of 4 holding x, y, z (x at offset " << x_offset
        << ")";
    return why.str();
  }
  if (bool(cloud.is_bigendian) != hostIsBigEndian()) return "the cloud's byte order is not this machine's";

  const std::uint64_t row_bytes = width * point_step;  // < 2^64: both are below 2^32
  // With more than one row the float stride must run on across rows.
  if (row_step < row_bytes || (height > 1 && row_step != row_bytes)) {
    why << "cloud row_step " << row_step << " is not width x point_step (" << row_bytes
        << "): padded rows are not supported";
    return why.str();
  }
  const std::uint64_t count = width * height;
  const std::uint64_t needed = count == 0 ? 0 : (height - 1) * row_step + row_bytes;
  if (std::uint64_t(cloud.data.size()) < needed) {
    why << "cloud data holds " << cloud.data.size() << " bytes, " << needed << " expected for " << width << " x "
        << height << " points";
    return why.str();
  }
  // Only with points: an empty cloud may have no data, and an offset past it is no pointer at all.
  const std::uint8_t* first = count == 0 ? nullptr : cloud.data.data() + x_offset;
  if (count > 0 && reinterpret_cast<std::uintptr_t>(first) % alignof(float) != 0)
    return "the cloud's data is not aligned for float reads";

  view.xyz = reinterpret_cast<const float*>(first);
  view.count = std::size_t(count);
  view.stride_floats = std::size_t(point_step / 4);
  return {};
}

std::string toIsometry(const geometry_msgs::Pose& msg, Eigen::Isometry3d& pose) {
  const Eigen::Vector3d t(msg.position.x, msg.position.y, msg.position.z);
  Eigen::Quaterniond q(msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z);
  if (!t.allFinite() || !q.coeffs().allFinite()) return "the pose has a non-finite value";
  const double norm = q.norm();
  // Far from 1 the message is not a rotation (a zero quaternion, a scaled one, a mix-up of fields):
  // normalising it would make up an orientation. Rounding in the publisher stays well within this.
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream why;
    why << "the pose's quaternion has norm " << norm << ", not 1 (tolerance " << kQuaternionNormTolerance << ")";
    return why.str();
  }
  q.coeffs() /= norm;
  pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = t;
  return {};
}

std::string toKeyframePoses(const kinect_vo_msgs::KeyframeGraph& msg, KeyframePoses& graph) {
  const std::size_t n = msg.ids.size();
  if (msg.stamps.size() != n || msg.poses.size() != n) {
    std::ostringstream why;
    why << "array lengths disagree: " << n << " ids, " << msg.stamps.size() << " stamps, " << msg.poses.size()
        << " poses";
    return why.str();
  }
  KeyframePoses converted;
  converted.revision = msg.revision;
  converted.ids.assign(msg.ids.begin(), msg.ids.end());
  converted.stamps.assign(msg.stamps.begin(), msg.stamps.end());
  converted.poses.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string why = toIsometry(msg.poses[i], converted.poses[i]);
    if (!why.empty()) return "keyframe " + std::to_string(msg.ids[i]) + ": " + why;
  }
  const std::string why = toIsometry(msg.correction, converted.map_T_fixed);
  if (!why.empty()) return "the correction: " + why;
  std::string problem = checkKeyframePoses(converted);
  if (!problem.empty()) return problem;
  graph = std::move(converted);
  return {};
}

kinect_vo_msgs::OctomapPtr toOctomapMsg(const OccupancyMap& map, bool binary, const std_msgs::Header& header) {
  auto msg = boost::make_shared<kinect_vo_msgs::Octomap>();
  msg->header = header;
  msg->binary = binary;
  msg->id = OccupancyMap::kTreeId;
  msg->resolution = map.resolution();
  msg->data = binary ? map.toBinaryBytes() : map.toFullBytes();
  return msg;
}

nav_msgs::OccupancyGridPtr toOccupancyGrid(ProjectedGrid&& grid, const std_msgs::Header& header, double origin_z) {
  auto msg = boost::make_shared<nav_msgs::OccupancyGrid>();
  msg->header = header;
  msg->info.map_load_time = header.stamp;
  msg->info.resolution = float(grid.resolution);
  msg->info.width = grid.width;
  msg->info.height = grid.height;
  msg->info.origin.position.x = grid.origin_x;
  msg->info.origin.position.y = grid.origin_y;
  msg->info.origin.position.z = origin_z;
  msg->info.origin.orientation.w = 1.0;
  msg->data = std::move(grid.cells);
  grid.cells.clear();
  return msg;
}

std_msgs::ColorRGBA heightColour(double z, double min_z, double max_z) {
  // Piecewise linear through blue, cyan, green, yellow, red: four equal segments.
  double t = max_z > min_z ? (z - min_z) / (max_z - min_z) : 0.5;
  if (!std::isfinite(t)) t = 0.5;
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int segment = std::min(int(t), 3);
  const float f = float(t - segment);
  std_msgs::ColorRGBA colour;
  colour.a = 1.0f;
  switch (segment) {
    case 0:  // blue -> cyan
      colour.b = 1.0f;
      colour.g = f;
      break;
    case 1:  // cyan -> green
      colour.g = 1.0f;
      colour.b = 1.0f - f;
      break;
    case 2:  // green -> yellow
      colour.g = 1.0f;
      colour.r = f;
      break;
    default:  // yellow -> red
      colour.r = 1.0f;
      colour.g = 1.0f - f;
      break;
  }
  return colour;
}

visualization_msgs::MarkerArrayPtr toMarkerArray(const std::vector<OccupiedCells>& by_depth,
                                                 const std_msgs::Header& header, const std::string& ns) {
  double min_z = INFINITY, max_z = -INFINITY;
  for (const OccupiedCells& cells : by_depth) {
    for (const Eigen::Vector3f& c : cells.centres) {
      min_z = std::min(min_z, double(c.z()));
      max_z = std::max(max_z, double(c.z()));
    }
  }

  auto msg = boost::make_shared<visualization_msgs::MarkerArray>();
  msg->markers.resize(by_depth.size());
  for (std::size_t i = 0; i < by_depth.size(); ++i) {
    const OccupiedCells& cells = by_depth[i];
    visualization_msgs::Marker& marker = msg->markers[i];
    marker.header = header;
    marker.ns = ns;
    marker.id = int(cells.depth);
    marker.type = visualization_msgs::Marker::CUBE_LIST;
    marker.pose.orientation.w = 1.0;
    if (cells.centres.empty()) {
      marker.action = visualization_msgs::Marker::DELETE;
      continue;
    }
    marker.action = visualization_msgs::Marker::ADD;
    marker.scale.x = marker.scale.y = marker.scale.z = cells.size;
    marker.color = heightColour(0.5 * (min_z + max_z), min_z, max_z);
    marker.points.resize(cells.centres.size());
    marker.colors.resize(cells.centres.size());
    for (std::size_t k = 0; k < cells.centres.size(); ++k) {
      const Eigen::Vector3f& c = cells.centres[k];
      marker.points[k].x = c.x();
      marker.points[k].y = c.y();
      marker.points[k].z = c.z();
      marker.colors[k] = heightColour(c.z(), min_z, max_z);
    }
  }
  return msg;
}

}  // namespace octomap_sink::convert
