// kinect_vo_pose_graph_bench: CPU time of one pose-graph optimisation against graph size, on synthetic circuits
// (a robot driving laps of a 3 m circle, keyframe odometry with 1 cm / 0.23 deg noise per edge, a loop edge to
// the same place one lap earlier every 10 keyframes, and one wrong loop that the consistency check must reject).
// Each size is built and optimised --repeats times (fresh graph each time, same seed); the table gives the median
// and the spread of the optimising thread's CPU time (one Ceres thread: the machine may be loaded, the wall clock
// counts other processes' time too), the process's CPU time and the wall time.
//   kinect_vo_pose_graph_bench [--repeats R] [--rounds K] [--no-wrong-loop] [N ...]
//   (default: 5 repeats; PoseGraphOptions' consistency rounds; with the wrong loop; 100 1000 10000 keyframes)

#include <time.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "kinect_vo/pose_graph.h"

namespace {

double cpuMs(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

Eigen::Isometry3d poseOnCircle(double angle) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(angle + M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(3 * std::cos(angle), 3 * std::sin(angle), 0.0);
  return pose;
}

Eigen::Isometry3d noise(std::mt19937& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d w(n(rng) * sigma_r, n(rng) * sigma_r, n(rng) * sigma_r);
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  d.translation() = Eigen::Vector3d(n(rng) * sigma_t, n(rng) * sigma_t, n(rng) * sigma_t);
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes;
  int repeats = 5;
  bool wrong_loop = true;
  kinect_vo::PoseGraphOptions options;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--repeats" && i + 1 < argc)
      repeats = std::max(1, std::atoi(argv[++i]));
    else if (std::string(argv[i]) == "--rounds" && i + 1 < argc)
      options.max_rounds = std::max(0, std::atoi(argv[++i]));
    else if (std::string(argv[i]) == "--no-wrong-loop")
      wrong_loop = false;
    else
      sizes.push_back(std::atoi(argv[i]));
  }
  if (sizes.empty()) sizes = {100, 1000, 10000};
  const int per_lap_max = 100;
  const double sigma_t = 0.01, sigma_r = 0.004;
  kinect_vo::Information6 information = kinect_vo::Information6::Zero();
  information.diagonal() << 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t),
      1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r);
  std::printf(
      "| keyframes | edges | loops | RMS error before [m] | after [m] | wrong loops rejected | rounds | iterations | "
      "thread CPU "
      "median [ms] | min - max [ms] | process CPU median [ms] | wall median [ms] | repeats |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int n : sizes) {
    const int per_lap = std::min(per_lap_max, n / 3);
    if (per_lap < 20) continue;
    std::vector<double> thread_ms, process_ms, wall_ms;
    double before = 0.0, after = 0.0;
    std::size_t edges = 0;
    int loops = 0, rejected = 0, iterations = 0, rounds = 0;
    for (int repeat = 0; repeat < repeats; ++repeat) {
      std::mt19937 rng(7);
      std::vector<Eigen::Isometry3d> truth;
      for (int i = 0; i < n; ++i) truth.push_back(poseOnCircle(2 * M_PI * i / per_lap));
      kinect_vo::PoseGraph graph;
      graph.addNode(truth[0]);
      Eigen::Isometry3d chained = truth[0];
      for (int i = 1; i < n; ++i) {
        kinect_vo::PoseGraphEdge edge;
        edge.from = i - 1;
        edge.to = i;
        edge.from_T_to = truth[i - 1].inverse() * truth[i] * noise(rng, sigma_t, sigma_r);
        edge.information = information;
        chained = chained * edge.from_T_to;
        graph.addNode(chained);
        graph.addEdge(edge);
      }
      loops = 0;
      for (int i = 0; i + per_lap < n; i += 10, ++loops) {
        kinect_vo::PoseGraphEdge loop;
        loop.from = i;
        loop.to = i + per_lap;
        loop.loop = true;
        loop.from_T_to = truth[i].inverse() * truth[i + per_lap] * noise(rng, sigma_t, sigma_r);
        loop.information = information;
        graph.addEdge(loop);
      }
      kinect_vo::PoseGraphEdge wrong;  // two places far apart on the circle claimed to be one
      wrong.from = 25;
      wrong.to = 75;
      wrong.loop = true;
      wrong.information = information;
      if (wrong_loop) {
        graph.addEdge(wrong);
        ++loops;
      }
      auto rms = [&] {
        double sum = 0.0;
        for (int i = 0; i < n; ++i) sum += (graph.pose(i).translation() - truth[i].translation()).squaredNorm();
        return std::sqrt(sum / n);
      };
      before = rms();
      const double thread_start = cpuMs(CLOCK_THREAD_CPUTIME_ID), process_start = cpuMs(CLOCK_PROCESS_CPUTIME_ID);
      const kinect_vo::PoseGraphReport report = graph.optimise(options);
      thread_ms.push_back(cpuMs(CLOCK_THREAD_CPUTIME_ID) - thread_start);
      process_ms.push_back(cpuMs(CLOCK_PROCESS_CPUTIME_ID) - process_start);
      wall_ms.push_back(report.time_ms);
      after = rms();
      edges = graph.edgeCount();
      rejected = report.loops_rejected;
      iterations = report.iterations;
      rounds = report.rounds;
    }
    std::printf("| %d | %zu | %d | %.4f | %.4f | %d | %d | %d | %.1f | %.1f - %.1f | %.1f | %.1f | %d |\n", n, edges,
                loops, before, after, rejected, rounds, iterations, median(thread_ms),
                *std::min_element(thread_ms.begin(), thread_ms.end()),
                *std::max_element(thread_ms.begin(), thread_ms.end()), median(process_ms), median(wall_ms), repeats);
  }
  return 0;
}
