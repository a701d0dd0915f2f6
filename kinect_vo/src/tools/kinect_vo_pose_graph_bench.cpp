// kinect_vo_pose_graph_bench: CPU time of one pose-graph optimisation against graph size, on synthetic circuits
// (a robot driving laps of a 3 m circle, keyframe odometry with 1 cm / 0.23 deg noise per edge, a loop edge to
// the same place one lap earlier every 10 keyframes, and one wrong loop that the consistency check must reject).
//   kinect_vo_pose_graph_bench [N ...]   (default: 100 1000 10000 keyframes)

#include <time.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <random>
#include <vector>

#include "kinect_vo/pose_graph.h"

namespace {

double cpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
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
  for (int i = 1; i < argc; ++i) sizes.push_back(std::atoi(argv[i]));
  if (sizes.empty()) sizes = {100, 1000, 10000};
  const int per_lap_max = 100;
  const double sigma_t = 0.01, sigma_r = 0.004;
  kinect_vo::Information6 information = kinect_vo::Information6::Zero();
  information.diagonal() << 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t),
      1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r);
  std::printf(
      "| keyframes | edges | loops | RMS error before [m] | after [m] | wrong loops rejected | CPU [ms] | "
      "wall [ms] |\n|---|---|---|---|---|---|---|---|\n");
  for (int n : sizes) {
    const int per_lap = std::min(per_lap_max, n / 3);
    if (per_lap < 20) continue;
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
    int loops = 0;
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
    graph.addEdge(wrong);
    ++loops;
    auto rms = [&] {
      double sum = 0.0;
      for (int i = 0; i < n; ++i) sum += (graph.pose(i).translation() - truth[i].translation()).squaredNorm();
      return std::sqrt(sum / n);
    };
    const double before = rms();
    const double cpu_start = cpuMs();
    const kinect_vo::PoseGraphReport report = graph.optimise();
    const double cpu = cpuMs() - cpu_start;
    std::printf("| %d | %zu | %d | %.4f | %.4f | %d | %.1f | %.1f |\n", n, graph.edgeCount(), loops, before, rms(),
                report.loops_rejected, cpu, report.time_ms);
  }
  return 0;
}
