// kinect_vo_rgbd_odometry_bench: OpenCV's dense odometry (contrib rgbd module: RgbdOdometry, photometric, or
// RgbdICPOdometry, photometric plus point-to-plane ICP) over the frames kinect_vo_offline reads, for the speed
// ratio the real-time benchmark reports and the peers of the fold benchmark. Frames are decoded and converted
// (grey, depth in metres) before timing; each frame's time is OpenCV's compute() against the previous frame,
// pyramids of the previous frame reused, i.e. the odometry alone. Writes summary.json and trajectory.txt (TUM
// format) into --out.

#include <sys/stat.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include "kinect_vo/tum_dataset.h"
#include "percentile.h"

namespace {

using kinect_vo::percentile;

const char* const kUsage =
    "usage: kinect_vo_rgbd_odometry_bench --dataset DIR --out DIR [--method M] [--frames N] [--threads N]\n"
    "                                     [--registration M]\n"
    "  --dataset DIR     TUM-format directory (as kinect_vo_offline reads it)\n"
    "  --out DIR         output directory (created): summary.json, trajectory.txt\n"
    "  --method M        rgbd (default): RgbdOdometry | rgbd_icp: RgbdICPOdometry\n"
    "  --frames N        use at most N frames\n"
    "  --threads N       OpenCV worker threads (default: all cores)\n"
    "  --registration M  auto (default) | off, as kinect_vo_offline\n";

// CPU time of the whole process [ms]: RgbdOdometry's own worker threads included.
double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset_dir, out, registration = "auto", method = "rgbd";
  long max_frames = -1;
  int threads = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    try {
      if (a == "--dataset" && has_value)
        dataset_dir = argv[++i];
      else if (a == "--out" && has_value)
        out = argv[++i];
      else if (a == "--frames" && has_value)
        max_frames = std::stol(argv[++i]);
      else if (a == "--threads" && has_value)
        threads = std::stoi(argv[++i]);
      else if (a == "--registration" && has_value)
        registration = argv[++i];
      else if (a == "--method" && has_value)
        method = argv[++i];
      else if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else {
        std::cerr << "kinect_vo_rgbd_odometry_bench: bad argument " << a << "\n" << kUsage;
        return 2;
      }
    } catch (const std::exception&) {
      std::cerr << "kinect_vo_rgbd_odometry_bench: " << a << " needs a number\n";
      return 2;
    }
  }
  if (dataset_dir.empty() || out.empty() || (registration != "auto" && registration != "off") ||
      (method != "rgbd" && method != "rgbd_icp")) {
    std::cerr << kUsage;
    return 2;
  }
  if (threads > 0) cv::setNumThreads(threads);
  if (::mkdir(out.c_str(), 0755) != 0 && errno != EEXIST) {
    std::cerr << "kinect_vo_rgbd_odometry_bench: cannot create " << out << ": " << std::strerror(errno) << "\n";
    return 2;
  }

  kinect_vo::TumDataset dataset;
  std::string error = dataset.open(
      dataset_dir, registration == "off" ? kinect_vo::RegistrationMode::kOff : kinect_vo::RegistrationMode::kAuto);
  if (!error.empty()) {
    std::cerr << "kinect_vo_rgbd_odometry_bench: " << error << "\n";
    return 2;
  }
  const std::size_t count = max_frames >= 0 ? std::min<std::size_t>(max_frames, dataset.size()) : dataset.size();

  // RgbdOdometry wants 8-bit grey and depth in metres (0 = none), as the VO's own frames carry it.
  std::vector<cv::Mat> grey(count), depth(count);
  std::vector<double> stamps(count);
  cv::Mat camera_matrix;
  std::size_t unreadable = 0;
  for (std::size_t i = 0; i < count; ++i) {
    kinect_vo::RgbdFrame frame;
    if (!dataset.load(i, frame).empty()) {
      ++unreadable;
      continue;
    }
    cv::cvtColor(frame.bgr, grey[i], cv::COLOR_BGR2GRAY);
    depth[i] = frame.depth;
    stamps[i] = frame.stamp;
    if (camera_matrix.empty())
      camera_matrix =
          (cv::Mat_<float>(3, 3) << frame.camera.fx, 0, frame.camera.cx, 0, frame.camera.fy, frame.camera.cy, 0, 0, 1);
  }
  if (camera_matrix.empty()) {
    std::cerr << "kinect_vo_rgbd_odometry_bench: no readable frame\n";
    return 2;
  }

  // OpenCV's defaults otherwise (depth 0..4 m, 4 pyramid levels, 7/7/7/10 iterations; ICP's normals from
  // its default estimator).
  const bool icp = method == "rgbd_icp";
  const std::string method_name = icp ? "RgbdICPOdometry" : "RgbdOdometry";
  cv::Ptr<cv::rgbd::Odometry> odometry;
  if (icp)
    odometry = cv::rgbd::RgbdICPOdometry::create(camera_matrix);
  else
    odometry = cv::rgbd::RgbdOdometry::create(camera_matrix);
  std::ofstream trajectory(out + "/trajectory.txt");
  trajectory << "# OpenCV " << method_name << " on " << dataset.info().name << ": t tx ty tz qx qy qz qw\n"
             << std::fixed;
  cv::Ptr<cv::rgbd::OdometryFrame> previous;
  cv::Mat world_T_camera = cv::Mat::eye(4, 4, CV_64FC1);
  std::vector<double> ms, cpu_ms;
  std::size_t failures = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (grey[i].empty()) continue;
    cv::Ptr<cv::rgbd::OdometryFrame> current = cv::rgbd::OdometryFrame::create(grey[i], depth[i]);
    if (previous) {
      cv::Mat previous_T_current;
      const auto start = std::chrono::steady_clock::now();
      const double cpu_start = processCpuMs();
      const bool ok = odometry->compute(current, previous, previous_T_current);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      cpu_ms.push_back(processCpuMs() - cpu_start);
      if (ok)
        world_T_camera = world_T_camera * previous_T_current;
      else
        ++failures;  // the pose is held
    } else {
      odometry->prepareFrameCache(current, cv::rgbd::OdometryFrame::CACHE_ALL);
    }
    Eigen::Matrix4d t;
    cv::cv2eigen(world_T_camera, t);
    const Eigen::Quaterniond q(t.block<3, 3>(0, 0));
    trajectory << std::setprecision(6) << stamps[i] << std::setprecision(7) << " " << t(0, 3) << " " << t(1, 3) << " "
               << t(2, 3) << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
    previous = current;
  }
  double total_ms = 0.0;
  for (double m : ms) total_ms += m;
  std::ofstream summary(out + "/summary.json");
  summary << std::fixed << std::setprecision(3) << "{\n  \"method\": \"OpenCV " << method_name << " " << CV_VERSION
          << "\",\n  \"dataset\": \"" << dataset.info().name << "\",\n  \"frames\": " << ms.size()
          << ",\n  \"unreadable\": " << unreadable << ",\n  \"failures\": " << failures
          << ",\n  \"threads\": " << cv::getNumThreads()
          << ",\n  \"fps\": " << (total_ms > 0 ? ms.size() * 1000.0 / total_ms : 0.0)
          << ",\n  \"ms_median\": " << percentile(ms, 50) << ",\n  \"ms_p95\": " << percentile(ms, 95)
          << ",\n  \"cpu_ms_median\": " << percentile(cpu_ms, 50) << ",\n  \"cpu_ms_p95\": " << percentile(cpu_ms, 95)
          << "\n}\n";
  std::cout << "kinect_vo_rgbd_odometry_bench: " << method_name << ", " << ms.size() << " frames, " << failures
            << " failed, " << std::fixed << std::setprecision(1) << (total_ms > 0 ? ms.size() * 1000.0 / total_ms : 0.0)
            << " fps\n";
  return 0;
}
