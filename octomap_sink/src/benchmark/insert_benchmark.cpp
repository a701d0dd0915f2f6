// Times OccupancyMap::insertCloud on Kinect-like 640x480 clouds.
//
//   octomap_sink_benchmark [--iterations N] [--resolution R] [--pixel-step S] [--no-downsample]
//                          [--trajectory groundtruth.txt] [--per-frame]
//                          [--input view|iterator|pcl] [--pcl-voxel-grid] [depth.png ...]
//
// --input: each cloud is first put in a sensor_msgs/PointCloud2 as the VO publishes it (x y z float32,
// point_step 12; not timed) and the timed part starts from the message, as in the map server: "view"
// is convert::viewXyz (no copy), "iterator" copies x y z out with sensor_msgs' PointCloud2 iterators,
// "pcl" converts with pcl::fromROSMsg into a pcl::PointCloud<PointXYZ>. Without --input the packed
// floats go straight to insertCloud. --pcl-voxel-grid downsamples with pcl::VoxelGrid (leaf = the
// resolution, in the map frame like insertCloud's own voxel keys) and inserts the centroids with the
// map's downsampling off, to compare PCL's filter with the one in insertCloud.
//
// Depth PNGs are 16-bit with TUM's scale (5000 per metre) and TUM freiburg1 intrinsics; several
// files are used in turn. Without files a synthetic room (walls 2-4 m away) stands in. With a
// TUM trajectory (t tx ty tz qx qy qz qw, camera optical frame in the world) each PNG is
// inserted at the pose nearest its timestamp (the file name), as a real run would; without one
// the camera moves slowly (5 mm and 0.3 deg per frame). Each configuration starts from an empty
// map. Wall time is what a frame costs; the thread's CPU time beside it shows how much of that
// is other processes taking the core (machines are shared).
#include <octomap_sink/occupancy_map.h>
#include <octomap_sink/ros/conversions.h>

#include <opencv2/imgcodecs.hpp>
#include <pcl/common/transforms.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl_conversions/pcl_conversions.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <limits>
#include <sstream>
#include <string>
#include <time.h>
#include <vector>

namespace {
// TUM RGB-D freiburg1 depth camera (Kinect v1).
constexpr double kFx = 517.3, kFy = 516.5, kCx = 318.6, kCy = 255.3;
constexpr double kDepthScale = 5000.0;  // PNG units per metre
constexpr int kWidth = 640, kHeight = 480;

using Cloud = std::vector<float>;  // x y z [m], optical frame

Cloud cloudFromDepth(const cv::Mat& depth, int step) {
  Cloud cloud;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < depth.rows; v += step)
    for (int u = 0; u < depth.cols; u += step) {
      const std::uint16_t raw = depth.at<std::uint16_t>(v, u);
      if (raw == 0) {
        cloud.insert(cloud.end(), {nan, nan, nan});  // as depth_image_proc marks no return
        continue;
      }
      const double z = raw / kDepthScale;
      cloud.insert(cloud.end(), {float((u - kCx) * z / kFx), float((v - kCy) * z / kFy), float(z)});
    }
  return cloud;
}

/// Depth of a camera in the middle of a 6 x 5 x 2.6 m room, 1.2 m above the floor.
cv::Mat syntheticDepth() {
  cv::Mat depth(kHeight, kWidth, CV_16UC1);
  for (int v = 0; v < kHeight; ++v)
    for (int u = 0; u < kWidth; ++u) {
      const double dx = (u - kCx) / kFx, dy = (v - kCy) / kFy;  // ray per unit depth
      double t = 4.0;                                           // far wall
      if (dx > 1e-9) t = std::min(t, 2.5 / dx);                 // right wall
      if (dx < -1e-9) t = std::min(t, -2.5 / dx);               // left wall
      if (dy > 1e-9) t = std::min(t, 1.2 / dy);                 // floor
      if (dy < -1e-9) t = std::min(t, -1.4 / dy);               // ceiling
      depth.at<std::uint16_t>(v, u) = std::uint16_t(std::min(65535.0, t * kDepthScale));
    }
  return depth;
}

/// TUM trajectory: time [s] -> world_T_camera.
using Trajectory = std::map<double, Eigen::Isometry3d>;

bool readTrajectory(const std::string& path, Trajectory& out) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(fields >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) return false;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(x, y, z);
    out.emplace(t, pose);
  }
  return !out.empty();
}

/// Pose nearest to time t [s], if one is within 20 ms.
const Eigen::Isometry3d* poseAt(const Trajectory& trajectory, double t) {
  auto after = trajectory.lower_bound(t);
  auto best = after;
  if (after == trajectory.end() || (after != trajectory.begin() && t - std::prev(after)->first < after->first - t))
    best = std::prev(after);
  return std::abs(best->first - t) <= 0.02 ? &best->second : nullptr;
}

/// Timestamp a TUM depth file is named after ("1305031229.528784.png") [s].
double stampOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return std::atof(path.c_str() + (slash == std::string::npos ? 0 : slash + 1));
}

/// The cloud as the VO publishes it: organised, x y z float32, point_step 12.
sensor_msgs::PointCloud2 toMessage(const Cloud& cloud, int width) {
  sensor_msgs::PointCloud2 msg;
  msg.width = std::uint32_t(width);
  msg.height = std::uint32_t(cloud.size() / 3 / std::size_t(width));
  sensor_msgs::PointCloud2Modifier modifier(msg);
  modifier.setPointCloud2Fields(3, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32);
  msg.is_dense = false;
  std::memcpy(msg.data.data(), cloud.data(), cloud.size() * sizeof(float));
  return msg;
}

/// Sensor-frame points of one voxel each: pcl::VoxelGrid's centroids in the map frame, moved back.
pcl::PointCloud<pcl::PointXYZ> voxelGridFiltered(const float* xyz, std::size_t count, std::size_t stride,
                                                 const Eigen::Isometry3d& world_T_sensor, double resolution) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  in->resize(count);
  in->is_dense = false;
  for (std::size_t i = 0; i < count; ++i)
    (*in)[i].getVector3fMap() = Eigen::Map<const Eigen::Vector3f>(xyz + i * stride);
  const Eigen::Affine3f to_world(world_T_sensor.matrix().cast<float>());
  pcl::transformPointCloud(*in, *in, to_world);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  grid.setLeafSize(float(resolution), float(resolution), float(resolution));
  pcl::PointCloud<pcl::PointXYZ> out;
  grid.filter(out);
  pcl::transformPointCloud(out, out, to_world.inverse());
  return out;
}

/// FNV-1a of the map's full serialisation: equal maps, equal hashes (to compare configurations).
std::uint64_t mapHash(const octomap_sink::OccupancyMap& map) {
  std::uint64_t hash = 1469598103934665603ull;
  for (const auto byte : map.toFullBytes()) hash = (hash ^ std::uint8_t(byte)) * 1099511628211ull;
  return hash;
}

double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const std::size_t i = std::min(values.size() - 1, std::size_t(std::ceil(q * values.size())) - 1);
  return values[i];
}

void usage() {
  std::fprintf(stderr,
               "usage: octomap_sink_benchmark [--iterations N] [--resolution R] [--pixel-step S]\n"
               "                              [--no-downsample] [--trajectory groundtruth.txt] [--per-frame]\n"
               "                              [--input view|iterator|pcl] [--pcl-voxel-grid] [depth.png ...]\n");
}
}  // namespace

int main(int argc, char** argv) {
  int iterations = 200;
  double resolution = 0.10;
  int step = 1;
  bool downsample = true;
  bool per_frame = false;
  bool pcl_voxel_grid = false;
  std::string input;  // empty: packed floats, no message
  std::string trajectory_file;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--iterations" && has_value)
      iterations = std::atoi(argv[++i]);
    else if (arg == "--resolution" && has_value)
      resolution = std::atof(argv[++i]);
    else if (arg == "--pixel-step" && has_value)
      step = std::atoi(argv[++i]);
    else if (arg == "--trajectory" && has_value)
      trajectory_file = argv[++i];
    else if (arg == "--no-downsample")
      downsample = false;
    else if (arg == "--per-frame")
      per_frame = true;
    else if (arg == "--input" && has_value)
      input = argv[++i];
    else if (arg == "--pcl-voxel-grid")
      pcl_voxel_grid = true;
    else if (arg == "-h" || arg == "--help") {
      usage();
      return 0;
    } else if (arg.rfind("--", 0) == 0)  // unknown option or one without its value
    {
      usage();
      return 2;
    } else
      files.push_back(arg);
  }
  if (iterations < 1 || step < 1 || !(resolution > 0.0) ||
      !(input.empty() || input == "view" || input == "iterator" || input == "pcl")) {
    usage();
    return 2;
  }

  Trajectory trajectory;
  if (!trajectory_file.empty() && !readTrajectory(trajectory_file, trajectory)) {
    std::fprintf(stderr, "cannot read the TUM trajectory %s\n", trajectory_file.c_str());
    return 1;
  }
  // Depth images are kept and turned into a cloud just before each insertion (not timed), as a
  // pipeline would; 200 clouds held at once would be 0.7 GB and cold in the cache.
  std::vector<cv::Mat> depths;
  std::vector<Eigen::Isometry3d> poses;  // per depth image, with a trajectory
  for (const std::string& file : files) {
    if (!trajectory.empty()) {
      const Eigen::Isometry3d* pose = poseAt(trajectory, stampOf(file));
      if (pose == nullptr) {
        std::fprintf(stderr, "no pose within 20 ms of %s, skipped\n", file.c_str());
        continue;
      }
      poses.push_back(*pose);
    }
    const cv::Mat depth = cv::imread(file, cv::IMREAD_ANYDEPTH);
    if (depth.empty() || depth.type() != CV_16UC1) {
      std::fprintf(stderr, "cannot read %s as a 16-bit depth PNG\n", file.c_str());
      return 1;
    }
    depths.push_back(depth);
  }
  if (!files.empty() && depths.empty()) return 1;
  if (depths.empty()) depths.push_back(syntheticDepth());

  std::printf(
      "%zu depth image(s), clouds of %zu points (%s, pixel step %d, %s), %d insertions each, resolution %.3f m\n",
      depths.size(), cloudFromDepth(depths[0], step).size() / 3, files.empty() ? "synthetic room" : "depth PNG", step,
      poses.empty() ? "slowly moving pose" : "trajectory poses", iterations, resolution);
  std::printf("input %s, downsampling by %s\n", input.empty() ? "packed floats" : input.c_str(),
              pcl_voxel_grid ? "pcl::VoxelGrid" : (downsample ? "insertCloud" : "nothing"));
  std::printf("%-11s %-10s %7s %8s %8s %8s %8s %9s %8s %8s %9s\n", "discretize", "downsample", "rays", "median", "p95",
              "max", "cpu_med", "occupied", "free", "memory", "input_med");
  // The map's hash is printed after each row (equal hashes: the same map).
  std::printf("%-11s %-10s %7s %8s %8s %8s %8s %9s %8s %8s %9s\n", "", "", "[-]", "[ms]", "[ms]", "[ms]", "[ms]",
              "[leaves]", "[leaves]", "[MiB]", "[ms]");

  for (bool discretize : {true, false}) {
    octomap_sink::MapParams params;
    params.resolution = resolution;
    params.discretize = discretize;
    params.downsample = downsample && !pcl_voxel_grid;
    octomap_sink::OccupancyMap map(params);

    // Optical frame of a camera 1.2 m up, looking along +x and turning left slowly.
    Eigen::Matrix3d optical_to_body;
    optical_to_body << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    std::vector<double> ms, cpu_ms, input_ms;
    std::size_t rays = 0;
    for (int i = 0; i < iterations; ++i) {
      const std::size_t frame = std::size_t(i) % depths.size();
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      if (!poses.empty())
        pose = poses[frame];
      else {
        pose.linear() =
            Eigen::AngleAxisd(i * 0.3 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical_to_body;
        pose.translation() = Eigen::Vector3d(0.005 * i, 0.0, 1.2);
      }
      const Cloud cloud = cloudFromDepth(depths[frame], step);
      const sensor_msgs::PointCloud2 msg =
          input.empty() ? sensor_msgs::PointCloud2() : toMessage(cloud, (kWidth + step - 1) / step);
      const double cpu_start = threadCpuMs();
      const auto start = std::chrono::steady_clock::now();
      // The points as insertCloud takes them: where from, how many, how many floats apart.
      const float* xyz = cloud.data();
      std::size_t count = cloud.size() / 3, stride = 3;
      Cloud copied;
      pcl::PointCloud<pcl::PointXYZ> converted;
      if (input == "view") {
        octomap_sink::convert::CloudView view;
        if (!octomap_sink::convert::viewXyz(msg, view).empty()) return 1;
        xyz = view.xyz, count = view.count, stride = view.stride_floats;
      } else if (input == "iterator") {
        copied.resize(std::size_t(msg.width) * msg.height * 3);
        float* out = copied.data();
        for (sensor_msgs::PointCloud2ConstIterator<float> it(msg, "x"); it != it.end(); ++it, out += 3)
          out[0] = it[0], out[1] = it[1], out[2] = it[2];
        xyz = copied.data(), count = copied.size() / 3, stride = 3;
      } else if (input == "pcl") {
        pcl::fromROSMsg(msg, converted);
        xyz = converted.data()->data, count = converted.size(), stride = sizeof(pcl::PointXYZ) / sizeof(float);
      }
      const auto converted_at = std::chrono::steady_clock::now();
      pcl::PointCloud<pcl::PointXYZ> filtered;
      if (pcl_voxel_grid) {
        filtered = voxelGridFiltered(xyz, count, stride, pose, resolution);
        xyz = filtered.data()->data, count = filtered.size(), stride = sizeof(pcl::PointXYZ) / sizeof(float);
      }
      const octomap_sink::InsertStats stats = map.insertCloud(xyz, count, stride, pose);
      const auto stop = std::chrono::steady_clock::now();
      cpu_ms.push_back(threadCpuMs() - cpu_start);
      ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
      input_ms.push_back(std::chrono::duration<double, std::milli>(converted_at - start).count());
      rays += stats.points_inserted;
      if (per_frame)
        std::printf("frame %4zu: %6zu rays, %6zu truncated, %7.2f ms\n", frame, stats.points_inserted,
                    stats.rays_truncated, ms.back());
    }
    std::printf("%-11s %-10s %7zu %8.2f %8.2f %8.2f %8.2f %9zu %8zu %8.2f %9.2f\n", discretize ? "on" : "off",
                downsample ? "on" : "off", rays / std::size_t(iterations), percentile(ms, 0.5), percentile(ms, 0.95),
                *std::max_element(ms.begin(), ms.end()), percentile(cpu_ms, 0.5), map.leafCounts().occupied,
                map.leafCounts().free, map.memoryUsage() / (1024.0 * 1024.0), percentile(input_ms, 0.5));
    std::printf("  map hash %016llx\n", static_cast<unsigned long long>(mapHash(map)));
  }
  return 0;
}
