#include "kinect_vo/pose_graph.h"

#include <array>
#include <chrono>
#include <cmath>
#include <exception>
#include <iomanip>
#include <memory>
#include <sstream>

#include <ceres/ceres.h>

namespace kinect_vo {
namespace {

// The relative pose of b seen from a against the measured one, whitened by the square root of the edge's
// information: r = L^T [a_T_b.t - m.t ; 2 vec(m.q^-1 * a_T_b.q)], so r^T r = e^T I e.
class RelativePoseError {
 public:
  RelativePoseError(const Eigen::Isometry3d& measured, const Information6& sqrt_information)
      : t_(measured.translation()),
        q_(Eigen::Quaterniond(measured.linear()).normalized()),
        sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* t_a, const T* q_a, const T* t_b, const T* q_b, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(t_a), pb(t_b);
    const Eigen::Map<const Eigen::Quaternion<T>> qa(q_a), qb(q_b);
    const Eigen::Quaternion<T> qa_inverse = qa.conjugate();
    const Eigen::Quaternion<T> q_ab = qa_inverse * qb;
    const Eigen::Matrix<T, 3, 1> t_ab = qa_inverse * (pb - pa);
    Eigen::Quaternion<T> dq = q_.template cast<T>().conjugate() * q_ab;
    // q and -q are one rotation: take the one near identity, or a small error would read as a half turn's
    // sign flip (harmless for a block-diagonal information, wrong with translation-rotation cross terms).
    if (dq.w() < T(0)) dq.coeffs() = -dq.coeffs();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r.template head<3>() = t_ab - t_.template cast<T>();
    r.template tail<3>() = T(2.0) * dq.vec();
    r.applyOnTheLeft(sqrt_information_.template cast<T>());
    return true;
  }

  static ceres::CostFunction* create(const PoseGraphEdge& edge, const Information6& sqrt_information) {
    return new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(
        new RelativePoseError(edge.from_T_to, sqrt_information));
  }

 private:
  Eigen::Vector3d t_;
  Eigen::Quaterniond q_;
  Information6 sqrt_information_;
};

Eigen::Matrix<double, 6, 1> edgeError(const PoseGraphEdge& edge, const Eigen::Isometry3d& a,
                                      const Eigen::Isometry3d& b) {
  const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  const Eigen::Quaterniond q_ab = qa.conjugate() * qb;
  const Eigen::Vector3d t_ab = qa.conjugate() * (b.translation() - a.translation());
  Eigen::Quaterniond dq = Eigen::Quaterniond(edge.from_T_to.linear()).normalized().conjugate() * q_ab;
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = t_ab - edge.from_T_to.translation();
  e.tail<3>() = 2.0 * dq.vec();
  return e;
}

// Upper-triangular L^T with L L^T = information; false when it is not positive definite.
bool sqrtInformation(const Information6& information, Information6& sqrt_information) {
  const Eigen::LLT<Information6> llt(information);
  if (llt.info() != Eigen::Success) return false;
  sqrt_information = llt.matrixL().transpose();
  return sqrt_information.allFinite();
}

// g2o's EdgeSE3 error is [R_m^T (t_ab - t_m); vec(dq)] (vec(dq) ~ angle / 2); ours is [t_ab - t_m; 2 vec(dq)]:
// e_ours = J e_g2o with J = diag(R_m, 2 I), so I_g2o = J^T I_ours J.
Information6 toG2oInformation(const PoseGraphEdge& edge) {
  Information6 j = Information6::Zero();
  j.topLeftCorner<3, 3>() = edge.from_T_to.linear();
  j.bottomRightCorner<3, 3>() = 2.0 * Eigen::Matrix3d::Identity();
  return j.transpose() * edge.information * j;
}

Information6 fromG2oInformation(const Information6& g2o, const Eigen::Isometry3d& from_T_to) {
  Information6 j_inverse = Information6::Zero();
  j_inverse.topLeftCorner<3, 3>() = from_T_to.linear().transpose();
  j_inverse.bottomRightCorner<3, 3>() = 0.5 * Eigen::Matrix3d::Identity();
  return j_inverse.transpose() * g2o * j_inverse;
}

// Index of each node's connected component over the active edges (union-find), so every component's first
// node can hold its gauge.
std::vector<int> components(std::size_t nodes, const std::vector<PoseGraphEdge>& edges) {
  std::vector<int> parent(nodes);
  for (std::size_t i = 0; i < nodes; ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const PoseGraphEdge& edge : edges)
    if (edge.active) {
      const int a = find(edge.from), b = find(edge.to);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  for (std::size_t i = 0; i < nodes; ++i) parent[i] = find(static_cast<int>(i));
  return parent;
}

ceres::LinearSolverType sparseSolver() {
  // Debian's Ceres is built with SuiteSparse; Eigen's sparse Cholesky is the fallback the library always has.
  return ceres::SPARSE_NORMAL_CHOLESKY;
}

}  // namespace

int PoseGraph::addNode(const Eigen::Isometry3d& world_T_node) {
  poses_.push_back(world_T_node);
  return static_cast<int>(poses_.size()) - 1;
}

int PoseGraph::addEdge(const PoseGraphEdge& edge) {
  const int n = static_cast<int>(poses_.size());
  if (edge.from < 0 || edge.to < 0 || edge.from >= n || edge.to >= n || edge.from == edge.to) return -1;
  Information6 unused;
  if (!edge.from_T_to.matrix().allFinite() || !edge.information.allFinite() ||
      !sqrtInformation(edge.information, unused))
    return -1;
  edges_.push_back(edge);
  // The Cholesky factor reads one triangle and chi2() the whole matrix: keep them one matrix.
  edges_.back().information = 0.5 * (edge.information + edge.information.transpose());
  return static_cast<int>(edges_.size()) - 1;
}

double PoseGraph::chi2(const PoseGraphEdge& edge) const {
  const Eigen::Matrix<double, 6, 1> e = edgeError(edge, poses_[edge.from], poses_[edge.to]);
  return e.dot(edge.information * e);
}

PoseGraphReport PoseGraph::optimise(const PoseGraphOptions& options) {
  PoseGraphReport report;
  const auto start = std::chrono::steady_clock::now();
  if (poses_.size() < 2 || edges_.empty()) {
    report.converged = report.usable = true;
    report.message = "nothing to optimise";
    return report;
  }
  try {
    // Ceres works on plain arrays: translation and quaternion (x y z w, Eigen's order) per node.
    std::vector<std::array<double, 3>> t(poses_.size());
    std::vector<std::array<double, 4>> q(poses_.size());
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      Eigen::Map<Eigen::Vector3d>(t[i].data()) = poses_[i].translation();
      Eigen::Map<Eigen::Quaterniond>(q[i].data()) = Eigen::Quaterniond(poses_[i].linear()).normalized();
    }
    const int rejection_passes = std::max(0, options.max_rounds);
    for (int round = 0; round <= rejection_passes; ++round) {
      ceres::Problem::Options problem_options;
      problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      ceres::Problem problem(problem_options);
      ceres::EigenQuaternionManifold quaternion_manifold;
      ceres::HuberLoss loop_loss(options.loop_loss_scale);
      for (const PoseGraphEdge& edge : edges_) {
        if (!edge.active) continue;
        Information6 sqrt_information;
        sqrtInformation(edge.information, sqrt_information);
        problem.AddResidualBlock(RelativePoseError::create(edge, sqrt_information), edge.loop ? &loop_loss : nullptr,
                                 t[edge.from].data(), q[edge.from].data(), t[edge.to].data(), q[edge.to].data());
      }
      for (std::size_t i = 0; i < poses_.size(); ++i)
        if (problem.HasParameterBlock(q[i].data())) problem.SetManifold(q[i].data(), &quaternion_manifold);
      // The first node of each connected component holds that component's gauge (for the whole graph: node 0,
      // the graph's frame); a component not tied to node 0 stays where it is as a whole.
      const std::vector<int> component = components(poses_.size(), edges_);
      for (std::size_t i = 0; i < poses_.size(); ++i)
        if (component[i] == static_cast<int>(i) && problem.HasParameterBlock(t[i].data())) {
          problem.SetParameterBlockConstant(t[i].data());
          problem.SetParameterBlockConstant(q[i].data());
        }
      ceres::Solver::Options solver_options;
      solver_options.linear_solver_type = sparseSolver();
      solver_options.max_num_iterations = options.max_iterations;
      solver_options.num_threads = std::max(1, options.threads);
      solver_options.logging_type = ceres::SILENT;
      ceres::Solver::Summary summary;
      ceres::Solve(solver_options, &problem, &summary);
      if (round == 0) report.initial_cost = summary.initial_cost;
      report.final_cost = summary.final_cost;
      report.iterations += static_cast<int>(summary.iterations.size());
      report.rounds = round + 1;
      report.usable = summary.IsSolutionUsable();
      report.converged = summary.termination_type == ceres::CONVERGENCE;
      report.message = summary.BriefReport();
      if (!report.usable) break;  // keep the poses of the last usable round
      for (std::size_t i = 0; i < poses_.size(); ++i) {
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.linear() = Eigen::Map<const Eigen::Quaterniond>(q[i].data()).normalized().toRotationMatrix();
        pose.translation() = Eigen::Map<const Eigen::Vector3d>(t[i].data());
        if (pose.matrix().allFinite()) poses_[i] = pose;
      }
      if (round == rejection_passes) break;
      // The consistency check: a loop that still disagrees with everything else is wrong, not the graph.
      int rejected = 0;
      for (PoseGraphEdge& edge : edges_)
        if (edge.loop && edge.active && chi2(edge) > options.reject_chi2) {
          edge.active = false;
          ++rejected;
        }
      report.loops_rejected += rejected;
      if (rejected == 0) break;
    }
  } catch (const std::exception& e) {
    report.converged = report.usable = false;
    report.message = std::string("optimisation failed: ") + e.what();
  }
  report.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::string PoseGraph::toG2o() const {
  std::ostringstream out;
  out << std::setprecision(17);
  for (std::size_t i = 0; i < poses_.size(); ++i) {
    const Eigen::Vector3d p = poses_[i].translation();
    const Eigen::Quaterniond qn = Eigen::Quaterniond(poses_[i].linear()).normalized();
    out << "VERTEX_SE3:QUAT " << i << " " << p.x() << " " << p.y() << " " << p.z() << " " << qn.x() << " " << qn.y()
        << " " << qn.z() << " " << qn.w() << "\n";
  }
  if (!poses_.empty()) out << "FIX 0\n";
  for (const PoseGraphEdge& edge : edges_) {
    if (!edge.active) continue;
    const Eigen::Vector3d p = edge.from_T_to.translation();
    const Eigen::Quaterniond qn = Eigen::Quaterniond(edge.from_T_to.linear()).normalized();
    out << "EDGE_SE3:QUAT " << edge.from << " " << edge.to << " " << p.x() << " " << p.y() << " " << p.z() << " "
        << qn.x() << " " << qn.y() << " " << qn.z() << " " << qn.w();
    const Information6 information = toG2oInformation(edge);
    for (int r = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c) out << " " << information(r, c);
    out << "\n";
  }
  return out.str();
}

std::string PoseGraph::fromG2o(const std::string& text, PoseGraph& graph) {
  graph = PoseGraph();
  std::istringstream in(text);
  std::string line;
  int number = 0;
  auto fail = [&](const std::string& why) {
    graph = PoseGraph();
    return "line " + std::to_string(number) + ": " + why;
  };
  auto isometry = [](const double* v) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    const Eigen::Quaterniond qn(v[6], v[3], v[4], v[5]);
    pose.linear() = qn.normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    return pose;
  };
  while (std::getline(in, line)) {
    ++number;
    std::istringstream fields(line);
    std::string tag;
    if (!(fields >> tag) || tag[0] == '#') continue;
    if (tag == "VERTEX_SE3:QUAT") {
      long id = -1;
      double v[7];
      if (!(fields >> id >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> v[6])) return fail("malformed vertex");
      if (id != static_cast<long>(graph.nodeCount())) return fail("vertex ids must be 0, 1, 2 ... in order");
      const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
      for (double x : v)
        if (!std::isfinite(x)) return fail("non-finite vertex");
      if (std::abs(norm - 1.0) > 0.01) return fail("quaternion not of unit length");
      graph.addNode(isometry(v));
    } else if (tag == "EDGE_SE3:QUAT") {
      long from = -1, to = -1;
      double v[7];
      if (!(fields >> from >> to >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> v[6]))
        return fail("malformed edge");
      PoseGraphEdge edge;
      edge.from = static_cast<int>(from);
      edge.to = static_cast<int>(to);
      for (double x : v)
        if (!std::isfinite(x)) return fail("non-finite edge");
      const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
      if (std::abs(norm - 1.0) > 0.01) return fail("quaternion not of unit length");
      edge.from_T_to = isometry(v);
      for (int r = 0; r < 6; ++r)
        for (int c = r; c < 6; ++c) {
          if (!(fields >> edge.information(r, c))) return fail("the information matrix needs 21 values");
          edge.information(c, r) = edge.information(r, c);
        }
      edge.information = fromG2oInformation(edge.information, edge.from_T_to);
      edge.loop = to != from + 1;
      if (from < 0 || to < 0 || from > 2000000000 || to > 2000000000 || graph.addEdge(edge) < 0)
        return fail("edge between unknown nodes, or with an information matrix that is not positive definite");
    }
  }
  return std::string();
}

}  // namespace kinect_vo
