#pragma once
// A pose graph of keyframes for the back-end: nodes are keyframe poses (world_T_keyframe), edges relative poses
// (from_T_to) with an information matrix, from the visual odometry between consecutive keyframes or from a
// verified loop closure. Optimised with Ceres on SE(3) (translation + unit quaternion on its manifold). Loop
// edges carry a robust loss, and a consistency check drops the loop edges that still disagree with the rest
// after optimisation and optimises again, so one wrong loop does not bend the graph. No ROS.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace kinect_vo {

using Information6 = Eigen::Matrix<double, 6, 6>;

/// A relative pose between two nodes. The residual's order is translation (x y z) then rotation (the vector part
/// of the error quaternion times 2, i.e. small angles in rad), and `information` weighs them in that order.
struct PoseGraphEdge {
  int from = -1, to = -1;
  Eigen::Isometry3d from_T_to = Eigen::Isometry3d::Identity();
  Information6 information = Information6::Identity();
  bool loop = false;   ///< a loop closure (robust loss, may be rejected) rather than an odometry edge
  bool active = true;  ///< false once the consistency check has rejected it
};

struct PoseGraphOptions {
  /// Huber loss on loop edges: quadratic while the whitened error's norm (the square root of its chi^2, 6
  /// degrees of freedom) is below this, linear beyond [-]. 4.1 is sqrt of chi^2's 99 % quantile, so a correct loop
  /// is down-weighted 1 % of the time. Huber, not a redescending loss: after a long drift a correct loop starts
  /// many sigmas off, and a loss that ignores it would leave the drift in place (measured: Cauchy at 1 rejected
  /// 16 of 20 correct loops of three laps).
  double loop_loss_scale = 4.1;
  /// A loop edge whose whitened squared error (chi^2, 6 degrees of freedom) stays above this after an
  /// optimisation is rejected: 22.46 is chi^2's 99.9 % quantile for 6 degrees of freedom.
  double reject_chi2 = 22.46;
  /// Consistency passes [-]: after each optimisation the loop edges above reject_chi2 are turned off and the
  /// graph is optimised again, at most this many times (0: optimise once, reject nothing).
  int max_rounds = 3;
  int max_iterations = 50;  ///< Levenberg-Marquardt iterations per round [-]
  int threads = 1;          ///< Ceres threads [-] (the back-end runs beside the VO on two cores)
};

struct PoseGraphReport {
  bool converged = false;  ///< Ceres reached its convergence criteria in the last round
  bool usable = false;     ///< the poses were updated (also when the iterations ran out first)
  int rounds = 0;
  int iterations = 0;         ///< over all rounds [-]
  double initial_cost = 0.0;  ///< Ceres cost before the first round [-]
  double final_cost = 0.0;    ///< after the last round [-]
  int loops_rejected = 0;     ///< loop edges the consistency check turned off in this call [-]
  double time_ms = 0.0;       ///< wall time [ms]
  std::string message;        ///< Ceres's summary of the last round, or why nothing was optimised
};

class PoseGraph {
 public:
  /// Adds a node at `world_T_node`; returns its index. The first node is held fixed (the gauge); so is the first
  /// node of any part of the graph that no edge ties to it.
  int addNode(const Eigen::Isometry3d& world_T_node);
  /// Adds an edge; returns its index, or -1 (nothing added) when a node index is out of range, the two are
  /// the same node, or the pose or information is not finite or the information not positive definite.
  int addEdge(const PoseGraphEdge& edge);

  /// Optimises every node but the first. Never throws.
  PoseGraphReport optimise(const PoseGraphOptions& options = PoseGraphOptions());

  std::size_t nodeCount() const { return poses_.size(); }
  std::size_t edgeCount() const { return edges_.size(); }
  const Eigen::Isometry3d& pose(int node) const { return poses_[node]; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  /// The whitened squared error of an edge at the current poses [-].
  double chi2(const PoseGraphEdge& edge) const;

  /// The graph in g2o's text format: VERTEX_SE3:QUAT id x y z qx qy qz qw, FIX 0, and EDGE_SE3:QUAT from to
  /// x y z qx qy qz qw followed by the upper triangle of the information matrix (21 values, row by row), in
  /// g2o's own error convention (translation in the measured frame, rotation as the quaternion's vector part),
  /// converted from and to this class's, so g2o and its datasets read the same weights. Rejected loop edges are
  /// left out.
  std::string toG2o() const;
  /// Reads that format (VERTEX ids must be 0, 1, 2 ... in order; other lines are ignored, FIX too: the first node
  /// is always the gauge). Edges
  /// read this way are odometry edges when they join consecutive nodes, loop edges otherwise. Returns an empty
  /// string on success, else the first problem ("line N: ..."); the graph is then left empty.
  static std::string fromG2o(const std::string& text, PoseGraph& graph);

 private:
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<PoseGraphEdge> edges_;
};

}  // namespace kinect_vo
