#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/pose_graph.h"

namespace kinect_vo {
namespace {

Eigen::Isometry3d poseAt(double x, double y, double z, double yaw) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

Eigen::Isometry3d perturbation(std::mt19937& rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(n(rng) * sigma_r, n(rng) * sigma_r, n(rng) * sigma_r);
  if (w.norm() > 0) d.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  d.translation() = Eigen::Vector3d(n(rng) * sigma_t, n(rng) * sigma_t, n(rng) * sigma_t);
  return d;
}

Information6 information(double sigma_t, double sigma_r) {
  Information6 info = Information6::Zero();
  info.diagonal() << 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t), 1 / (sigma_r * sigma_r),
      1 / (sigma_r * sigma_r), 1 / (sigma_r * sigma_r);
  return info;
}

// A robot driving `laps` laps of a 3 m circle: true poses, and a graph whose nodes chain noisy odometry.
struct Circuit {
  std::vector<Eigen::Isometry3d> truth;
  PoseGraph graph;
  int per_lap = 0;
};

Circuit makeCircuit(int per_lap, int laps, double sigma_t, double sigma_r, unsigned seed) {
  Circuit c;
  c.per_lap = per_lap;
  std::mt19937 rng(seed);
  for (int i = 0; i < per_lap * laps; ++i) {
    const double a = 2 * M_PI * i / per_lap;
    c.truth.push_back(poseAt(3 * std::cos(a), 3 * std::sin(a), 0.1 * std::sin(3 * a), a + M_PI / 2));
  }
  c.graph.addNode(c.truth[0]);
  Eigen::Isometry3d chained = c.truth[0];
  for (std::size_t i = 1; i < c.truth.size(); ++i) {
    PoseGraphEdge edge;
    edge.from = static_cast<int>(i) - 1;
    edge.to = static_cast<int>(i);
    edge.from_T_to = c.truth[i - 1].inverse() * c.truth[i] * perturbation(rng, sigma_t, sigma_r);
    edge.information = information(sigma_t, sigma_r);
    chained = chained * edge.from_T_to;
    c.graph.addNode(chained);
    EXPECT_GE(c.graph.addEdge(edge), 0);
  }
  return c;
}

void addLoop(Circuit& c, int from, int to, std::mt19937& rng, double sigma_t, double sigma_r) {
  PoseGraphEdge loop;
  loop.from = from;
  loop.to = to;
  loop.loop = true;
  loop.from_T_to = c.truth[from].inverse() * c.truth[to] * perturbation(rng, sigma_t, sigma_r);
  loop.information = information(sigma_t, sigma_r);
  ASSERT_GE(c.graph.addEdge(loop), 0);
}

double rmsError(const Circuit& c) {
  double sum = 0.0;
  for (std::size_t i = 0; i < c.truth.size(); ++i)
    sum += (c.graph.pose(static_cast<int>(i)).translation() - c.truth[i].translation()).squaredNorm();
  return std::sqrt(sum / c.truth.size());
}

TEST(PoseGraph, LoopClosuresTakeOutTheDriftOfThreeLaps) {
  Circuit c = makeCircuit(100, 3, 0.01, 0.004, 7);
  const double before = rmsError(c);
  std::mt19937 rng(8);
  for (int i = 0; i < 200; i += 10) addLoop(c, i, i + 100, rng, 0.01, 0.004);  // each place seen again a lap later
  const PoseGraphReport report = c.graph.optimise();
  EXPECT_TRUE(report.converged) << report.message;
  EXPECT_EQ(report.loops_rejected, 0);
  const double after = rmsError(c);
  EXPECT_GT(before, 0.10) << "the test needs drift to correct";
  EXPECT_LT(after, 0.4 * before) << "before " << before << " m, after " << after << " m";
  // Every loop is right, so the robust loss must end where plain least squares does (the optimum).
  Circuit least_squares = makeCircuit(100, 3, 0.01, 0.004, 7);
  std::mt19937 same_rng(8);
  for (int i = 0; i < 200; i += 10) addLoop(least_squares, i, i + 100, same_rng, 0.01, 0.004);
  PoseGraphOptions no_robust_loss;
  no_robust_loss.loop_loss_scale = 1e6;
  least_squares.graph.optimise(no_robust_loss);
  EXPECT_LT(std::abs(after - rmsError(least_squares)), 1e-3);
  // The first node is the gauge: it never moves.
  EXPECT_LT((c.graph.pose(0).translation() - c.truth[0].translation()).norm(), 1e-12);
}

TEST(PoseGraph, AWrongLoopIsRejectedAndDoesNotBendTheGraph) {
  Circuit right = makeCircuit(100, 3, 0.01, 0.004, 11);
  Circuit wrong = makeCircuit(100, 3, 0.01, 0.004, 11);
  std::mt19937 rng_a(12), rng_b(12);
  for (int i = 0; i < 200; i += 10) {
    addLoop(right, i, i + 100, rng_a, 0.01, 0.004);
    addLoop(wrong, i, i + 100, rng_b, 0.01, 0.004);
  }
  // Perceptual aliasing: node 25 claims to be where node 175 is (they are 6 m apart on the circle).
  PoseGraphEdge alias;
  alias.from = 25;
  alias.to = 175;
  alias.loop = true;
  alias.from_T_to = Eigen::Isometry3d::Identity();
  alias.information = information(0.01, 0.004);
  const int alias_index = wrong.graph.addEdge(alias);
  ASSERT_GE(alias_index, 0);

  right.graph.optimise();
  const PoseGraphReport report = wrong.graph.optimise();
  EXPECT_TRUE(report.converged) << report.message;
  EXPECT_EQ(report.loops_rejected, 1);
  EXPECT_FALSE(wrong.graph.edges()[alias_index].active);
  for (std::size_t e = 0; e < wrong.graph.edgeCount(); ++e)
    if (static_cast<int>(e) != alias_index) {
      EXPECT_TRUE(wrong.graph.edges()[e].active) << "edge " << e;
    }
  // Once it is out, the result is the one without it.
  EXPECT_LT(std::abs(rmsError(wrong) - rmsError(right)), 1e-4);
}

TEST(PoseGraph, TheErrorDoesNotDependOnWhichQuaternionSignARotationComesOutWith) {
  // a and b on either side of a yaw of -120 deg, where Eigen's rotation-to-quaternion conversion changes
  // branch and gives them opposite signs. With translation-rotation cross terms in the information, the error
  // must still be the one of the same pair turned by 90 deg.
  Information6 info = information(0.01, 0.004);
  info(0, 5) = info(5, 0) = 0.3 * std::sqrt(info(0, 0) * info(5, 5));
  info(1, 3) = info(3, 1) = -0.2 * std::sqrt(info(1, 1) * info(3, 3));
  const Eigen::Isometry3d a = poseAt(1, 2, 0, -2 * M_PI / 3 + 0.01), b = poseAt(1.2, 2.1, 0.05, -2 * M_PI / 3 - 0.02);
  PoseGraphEdge edge;
  edge.from = 0;
  edge.to = 1;
  edge.from_T_to = a.inverse() * b * poseAt(0.01, -0.02, 0.0, 0.01);  // slightly wrong
  edge.information = info;
  PoseGraph near_half_turn, turned;
  near_half_turn.addNode(a);
  near_half_turn.addNode(b);
  const Eigen::Isometry3d g = poseAt(0, 0, 0, M_PI / 2);
  turned.addNode(g * a);
  turned.addNode(g * b);
  ASSERT_GE(near_half_turn.addEdge(edge), 0);
  ASSERT_GE(turned.addEdge(edge), 0);
  const double chi2 = near_half_turn.chi2(near_half_turn.edges()[0]);
  EXPECT_GT(chi2, 1.0);
  EXPECT_NEAR(chi2, turned.chi2(turned.edges()[0]), 1e-6 * chi2);
}

TEST(PoseGraph, APartNotTiedToTheFirstNodeKeepsItsOwnGauge) {
  PoseGraph graph;
  for (int i = 0; i < 4; ++i) graph.addNode(poseAt(i, 0, 0, 0));
  PoseGraphEdge first, second;
  first.from = 0;
  first.to = 1;
  first.from_T_to = poseAt(1.1, 0, 0, 0);
  second.from = 2;
  second.to = 3;
  second.from_T_to = poseAt(0.9, 0, 0, 0);
  ASSERT_GE(graph.addEdge(first), 0);
  ASSERT_GE(graph.addEdge(second), 0);
  const PoseGraphReport report = graph.optimise();
  EXPECT_TRUE(report.converged) << report.message;
  EXPECT_NEAR(graph.pose(0).translation().x(), 0.0, 1e-9);
  EXPECT_NEAR(graph.pose(1).translation().x(), 1.1, 1e-6);
  EXPECT_NEAR(graph.pose(2).translation().x(), 2.0, 1e-9);  // its component's gauge
  EXPECT_NEAR(graph.pose(3).translation().x(), 2.9, 1e-6);
}

TEST(PoseGraph, BadEdgesAreRefused) {
  PoseGraph graph;
  graph.addNode(Eigen::Isometry3d::Identity());
  graph.addNode(poseAt(1, 0, 0, 0));
  PoseGraphEdge edge;
  edge.from = 0;
  edge.to = 1;
  EXPECT_GE(graph.addEdge(edge), 0);
  PoseGraphEdge same = edge;
  same.to = 0;
  EXPECT_EQ(graph.addEdge(same), -1);
  PoseGraphEdge unknown = edge;
  unknown.to = 2;
  EXPECT_EQ(graph.addEdge(unknown), -1);
  PoseGraphEdge nan = edge;
  nan.from_T_to.translation().x() = std::nan("");
  EXPECT_EQ(graph.addEdge(nan), -1);
  PoseGraphEdge singular = edge;
  singular.information.setZero();
  EXPECT_EQ(graph.addEdge(singular), -1);
  EXPECT_EQ(graph.edgeCount(), 1u);
}

TEST(PoseGraph, NothingToOptimiseIsNotAnError) {
  PoseGraph graph;
  EXPECT_TRUE(graph.optimise().usable);
  graph.addNode(Eigen::Isometry3d::Identity());
  EXPECT_TRUE(graph.optimise().converged);
}

TEST(PoseGraph, G2oTextRoundTrips) {
  Circuit c = makeCircuit(20, 2, 0.01, 0.004, 3);
  std::mt19937 rng(4);
  addLoop(c, 2, 22, rng, 0.01, 0.004);
  const std::string text = c.graph.toG2o();
  EXPECT_NE(text.find("VERTEX_SE3:QUAT 0 "), std::string::npos);
  EXPECT_NE(text.find("EDGE_SE3:QUAT 2 22 "), std::string::npos);
  PoseGraph read;
  ASSERT_EQ(PoseGraph::fromG2o(text, read), "");
  ASSERT_EQ(read.nodeCount(), c.graph.nodeCount());
  ASSERT_EQ(read.edgeCount(), c.graph.edgeCount());
  for (std::size_t i = 0; i < read.nodeCount(); ++i)
    EXPECT_LT((read.pose(i).matrix() - c.graph.pose(i).matrix()).norm(), 1e-12);
  for (std::size_t e = 0; e < read.edgeCount(); ++e) {
    EXPECT_EQ(read.edges()[e].loop, c.graph.edges()[e].loop);
    const double size = c.graph.edges()[e].information.norm();
    EXPECT_LT((read.edges()[e].information - c.graph.edges()[e].information).norm(), 1e-9 * size);
  }
  // g2o's convention: the rotation block of an isotropic information is 4x ours (its error is half the angle).
  const std::size_t line_start = text.find("EDGE_SE3:QUAT 0 1 ");
  std::istringstream edge_line(text.substr(line_start, text.find('\n', line_start) - line_start));
  std::string tag;
  double skip, information_xx = 0.0, value = 0.0;
  edge_line >> tag >> skip >> skip;
  for (int i = 0; i < 7; ++i) edge_line >> skip;
  std::vector<double> upper;
  while (edge_line >> value) upper.push_back(value);
  ASSERT_EQ(upper.size(), 21u);
  information_xx = upper[0];
  EXPECT_NEAR(information_xx, 1e4, 1e-6);
  EXPECT_NEAR(upper[15], 4.0 / (0.004 * 0.004), 1e-3);  // (3,3): the first rotation entry
}

TEST(PoseGraph, MalformedG2oIsRefusedWithTheLine) {
  PoseGraph graph;
  EXPECT_EQ(
      PoseGraph::fromG2o("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 5 0 0 0 0 0 0 1\n", graph).substr(0, 7),
      "line 2:");
  EXPECT_EQ(graph.nodeCount(), 0u);
  EXPECT_NE(PoseGraph::fromG2o("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 3\n", graph), "");
  EXPECT_NE(PoseGraph::fromG2o("VERTEX_SE3:QUAT 0 nan 0 0 0 0 0 1\n", graph), "");
  EXPECT_NE(PoseGraph::fromG2o("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1\n", graph), "");
  EXPECT_EQ(PoseGraph::fromG2o("# a comment\nFIX 0\n", graph), "");
}

}  // namespace
}  // namespace kinect_vo
