// Measures the keyframe clouds the map server keeps so the map can follow the back-end (keyframe_clouds.h):
// their bytes at a voxel size, the cost of filtering one frame (which the map server pays for every frame), and
// the time of a rebuild from N keyframe clouds.
//
//   octomap_sink_keyframe_benchmark [--voxel V] [--max-points N] [--resolution R] [--keyframes N1,N2,...]
//                                   [--repeat R] [--trajectory groundtruth.txt] depth.png ...
//
// Depth PNGs are 16-bit with TUM's scale (5000 per metre) and TUM freiburg1 intrinsics, turned into 640x480
// organised clouds (NaN where there is no depth), as the VO publishes them. Each is filtered with voxelFilterCloud
// (timed: wall and the thread's CPU time, the best of --repeat runs per frame, as the machine is shared). For the
// rebuilds, N keyframes take the filtered clouds in turn and are
// placed around a circle of 2 m radius, 0.2 m apart (the back-end's keyframe distance), so a large N laps the
// circle many times as a robot revisiting a room does; with a TUM trajectory each keyframe also carries its
// frame's motion relative to the first frame (so the views are not all level). The rebuild is
// KeyframeClouds::rebuild into an empty map of the given resolution, as MapFollower and save_map run it.
#include <octomap_sink/keyframe_clouds.h>
#include <octomap_sink/occupancy_map.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <time.h>
#include <unistd.h>
#include <vector>

namespace {
constexpr double kFx = 517.3, kFy = 516.5, kCx = 318.6, kCy = 255.3;  // TUM freiburg1 depth camera
constexpr double kDepthScale = 5000.0;                                // PNG units per metre
constexpr double kCircleRadius = 2.0;                                 // [m]
constexpr double kKeyframeSpacing = 0.2;                              // [m] along the circle

std::vector<float> cloudFromDepth(const cv::Mat& depth) {
  std::vector<float> cloud;
  cloud.reserve(std::size_t(depth.rows) * depth.cols * 3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const std::uint16_t raw = depth.at<std::uint16_t>(v, u);
      if (raw == 0) {
        cloud.insert(cloud.end(), {nan, nan, nan});
        continue;
      }
      const double z = raw / kDepthScale;
      cloud.insert(cloud.end(), {float((u - kCx) * z / kFx), float((v - kCy) * z / kFy), float(z)});
    }
  return cloud;
}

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

const Eigen::Isometry3d* poseAt(const Trajectory& trajectory, double t) {
  auto after = trajectory.lower_bound(t);
  auto best = after;
  if (after == trajectory.end() || (after != trajectory.begin() && t - std::prev(after)->first < after->first - t))
    best = std::prev(after);
  return std::abs(best->first - t) <= 0.02 ? &best->second : nullptr;
}

double stampOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return std::atof(path.c_str() + (slash == std::string::npos ? 0 : slash + 1));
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

/// Resident set of this process [MiB].
double residentMiB() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return double(resident) * double(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

/// Camera optical frame at keyframe k on the circle, looking outwards, 1.2 m up.
Eigen::Isometry3d circlePose(std::size_t k) {
  const double angle = double(k) * kKeyframeSpacing / kCircleRadius;
  Eigen::Matrix3d optical_to_body;
  optical_to_body << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix() * optical_to_body;
  pose.translation() = Eigen::Vector3d(kCircleRadius * std::cos(angle), kCircleRadius * std::sin(angle), 1.2);
  return pose;
}

void usage() {
  std::fprintf(
      stderr,
      "usage: octomap_sink_keyframe_benchmark [--voxel V] [--max-points N] [--resolution R]\n"
      "                                       [--keyframes N1,N2,...] [--repeat R] [--trajectory groundtruth.txt]\n"
      "                                       depth.png ...\n");
}
}  // namespace

int main(int argc, char** argv) {
  double voxel = 0.05, resolution = 0.10;
  long max_points = 4000;
  int repeat = 1;
  std::vector<std::size_t> keyframe_counts = {100, 1000};
  std::string trajectory_file;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--voxel" && has_value)
      voxel = std::atof(argv[++i]);
    else if (arg == "--max-points" && has_value)
      max_points = std::atol(argv[++i]);
    else if (arg == "--repeat" && has_value)
      repeat = std::atoi(argv[++i]);
    else if (arg == "--resolution" && has_value)
      resolution = std::atof(argv[++i]);
    else if (arg == "--trajectory" && has_value)
      trajectory_file = argv[++i];
    else if (arg == "--keyframes" && has_value) {
      keyframe_counts.clear();
      std::stringstream list(argv[++i]);
      std::string item;
      while (std::getline(list, item, ',')) keyframe_counts.push_back(std::size_t(std::atol(item.c_str())));
    } else if (arg == "-h" || arg == "--help") {
      usage();
      return 0;
    } else if (arg.rfind("--", 0) == 0) {
      usage();
      return 2;
    } else {
      files.push_back(arg);
    }
  }
  if (files.empty() || !(voxel > 0.0) || max_points < 1 || !(resolution > 0.0) || repeat < 1) {
    usage();
    return 2;
  }
  Trajectory trajectory;
  if (!trajectory_file.empty() && !readTrajectory(trajectory_file, trajectory)) {
    std::fprintf(stderr, "cannot read the TUM trajectory %s\n", trajectory_file.c_str());
    return 1;
  }

  // ---- filtering: bytes per kept cloud and the cost per frame ----
  std::vector<std::vector<float>> kept;
  std::vector<cv::Mat> depths;              // to insert the full clouds for comparison
  std::vector<Eigen::Isometry3d> relative;  // frame's motion relative to the first frame (identity without poses)
  std::vector<double> bytes, wall_ms, cpu_ms;
  const Eigen::Isometry3d* first_pose = nullptr;
  for (const std::string& file : files) {
    const cv::Mat depth = cv::imread(file, cv::IMREAD_ANYDEPTH);
    if (depth.empty() || depth.type() != CV_16UC1) {
      std::fprintf(stderr, "cannot read %s as a 16-bit depth PNG\n", file.c_str());
      return 1;
    }
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    if (!trajectory.empty()) {
      const Eigen::Isometry3d* pose = poseAt(trajectory, stampOf(file));
      if (pose == nullptr) {
        std::fprintf(stderr, "no pose within 20 ms of %s, skipped\n", file.c_str());
        continue;
      }
      if (first_pose == nullptr) first_pose = pose;
      motion = first_pose->inverse() * *pose;
    }
    const std::vector<float> cloud = cloudFromDepth(depth);
    std::vector<float> filtered;
    double best_wall = std::numeric_limits<double>::infinity(), best_cpu = best_wall;
    for (int r = 0; r < repeat; ++r) {
      const double cpu_start = threadCpuMs();
      const auto start = std::chrono::steady_clock::now();
      filtered = octomap_sink::voxelFilterCloud(cloud.data(), cloud.size() / 3, 3, voxel, std::size_t(max_points));
      best_wall = std::min(best_wall,
                           std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      best_cpu = std::min(best_cpu, threadCpuMs() - cpu_start);
    }
    wall_ms.push_back(best_wall);
    cpu_ms.push_back(best_cpu);
    bytes.push_back(double(filtered.capacity() * sizeof(float)));
    kept.push_back(std::move(filtered));
    depths.push_back(depth);
    relative.push_back(motion);
  }
  if (kept.empty()) return 1;
  std::size_t at_cap = 0;
  for (const std::vector<float>& cloud : kept) at_cap += cloud.size() / 3 == std::size_t(max_points);
  std::printf("%zu depth images (640x480), voxel %.3f m, at most %ld points per kept cloud\n", kept.size(), voxel,
              max_points);
  std::printf("kept cloud [bytes]: median %.0f, min %.0f, max %.0f; %zu of %zu clouds at max-points\n",
              percentile(bytes, 0.5), *std::min_element(bytes.begin(), bytes.end()),
              *std::max_element(bytes.begin(), bytes.end()), at_cap, kept.size());
  std::printf("voxelFilterCloud per frame [ms] (best of %d): wall median %.2f, p95 %.2f; CPU median %.2f, p95 %.2f\n",
              repeat, percentile(wall_ms, 0.5), percentile(wall_ms, 0.95), percentile(cpu_ms, 0.5),
              percentile(cpu_ms, 0.95));
  const double median_bytes = percentile(bytes, 0.5);
  std::printf("10,000 keyframes at the median: %.0f MiB of points (at max-points: %.0f MiB)\n",
              1e4 * median_bytes / (1024.0 * 1024.0), 1e4 * 12.0 * double(max_points) / (1024.0 * 1024.0));

  // ---- rebuilds ----
  std::printf("%10s %10s %10s %10s %10s %10s %10s %10s %10s %10s %12s\n", "keyframes", "kf_MiB", "rss_MiB", "snap_ms",
              "wall_ms", "cpu_ms", "cpu_ms/kf", "rays/kf", "occupied", "map_MiB", "full_cpu/kf");
  for (const std::size_t n : keyframe_counts) {
    const double rss_before = residentMiB();
    octomap_sink::KeyframeClouds clouds;
    std::map<std::int64_t, Eigen::Isometry3d> poses;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t frame = k % kept.size();
      clouds.add(std::int64_t(k), double(k), kept[frame]);  // a copy each: N distinct clouds, as N keyframes hold
      poses[std::int64_t(k)] = circlePose(k) * relative[frame];
    }
    const double rss_after = residentMiB();
    const auto snap_start = std::chrono::steady_clock::now();
    const octomap_sink::KeyframeClouds snapshot = clouds;  // what MapFollower copies under its lock
    const double snap_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - snap_start).count();

    octomap_sink::MapParams params;
    params.resolution = resolution;
    octomap_sink::OccupancyMap map(params);
    octomap_sink::RebuildStats stats;
    const double cpu_start = threadCpuMs();
    const auto start = std::chrono::steady_clock::now();
    snapshot.rebuild(
        map,
        [&poses](std::int64_t id, Eigen::Isometry3d& pose) {
          pose = poses.at(id);
          return true;
        },
        nullptr, &stats);
    const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const double cpu = threadCpuMs() - cpu_start;
    const double inserted = double(std::max<std::size_t>(1, stats.keyframes_inserted));

    // For scale, under the same load: the full 640x480 clouds of the first (at most 100) keyframes inserted at the
    // same poses, as the live map took them.
    const std::size_t compared = std::min<std::size_t>(n, 100);
    octomap_sink::OccupancyMap full(params);
    double full_cpu = 0.0;
    for (std::size_t k = 0; k < compared; ++k) {
      const std::vector<float> cloud = cloudFromDepth(depths[k % depths.size()]);
      const double full_start = threadCpuMs();
      full.insertCloud(cloud.data(), cloud.size() / 3, 3, poses.at(std::int64_t(k)));
      full_cpu += threadCpuMs() - full_start;
    }
    std::printf("%10zu %10.1f %10.1f %10.2f %10.0f %10.0f %10.2f %10.0f %10zu %10.1f %12.2f\n", n,
                double(clouds.bytes()) / (1024.0 * 1024.0), rss_after - rss_before, snap_ms, wall, cpu, cpu / inserted,
                double(stats.points_inserted) / inserted, map.leafCounts().occupied,
                double(map.memoryUsage()) / (1024.0 * 1024.0), full_cpu / double(std::max<std::size_t>(1, compared)));
  }
  return 0;
}
