#pragma once
// The back-end (METHOD.md's fourth stage, the map): a keyframe pose graph over the visual odometry, loop
// closures found by appearance and by pose and verified geometrically, robust pose-graph optimisation
// (pose_graph.h) and, optionally, local bundle adjustment. It never changes the VO's own estimate: it gives a
// correction (map_T_fixed) and corrected keyframe poses, which the trajectory, the map and TF follow.
//
// Threads: the VO hands it keyframes (addKeyframe never waits for the optimisation). With `inline_mode` (the
// offline runner's --sequential, the graph's lock-step mode) each keyframe is processed before addKeyframe
// returns, so runs are deterministic; otherwise a worker thread at a lower priority than the VO processes them.
// Every public function is thread-safe. No ROS.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/loop_closure.h"
#include "kinect_vo/pose_graph.h"
#include "kinect_vo/vo_config.h"

namespace kinect_vo {

/// One keyframe as the VO hands it over (a TRACKING or RECOVERED frame the keyframe rule picked).
struct KeyframeInput {
  LoopKeyframe frame;  ///< id, stamp, camera, features; world_T_camera = the VO's fixed_T_camera (raw)
  std::uint32_t segment = 0;
  /// Per feature, the VO landmark it was merged into (PoseRecord::landmark_ids of the frame's pose).
  std::vector<int> landmark_ids;
  /// Information of the VO pose of this frame relative to its local model (refinement Hessian or inlier
  /// statistics), PoseGraphEdge's residual order.
  Information6 tracking_information = Information6::Identity();
  int inliers = 0;  ///< the frame's VO inliers [-]
};

/// One loop candidate and what became of it.
struct LoopRecord {
  enum Outcome { kRejectedGeometry, kAccepted, kRejectedConsistency };
  std::int64_t query_id = 0, candidate_id = 0;
  double query_stamp = 0.0, candidate_stamp = 0.0;  ///< [s]
  bool by_appearance = false, by_pose = false;      ///< how the candidate was proposed
  double score = 0.0;                               ///< normalised appearance score (0 when by pose only)
  Outcome outcome = kRejectedGeometry;
  std::string reason;  ///< for a rejection
  int inliers = 0;
  double verify_ms = 0.0;
};

struct BackendStatus {
  std::size_t keyframes = 0;
  std::size_t loops_found = 0;     ///< candidates verified [-]
  std::size_t loops_accepted = 0;  ///< loop edges in the graph and not rejected [-]
  std::size_t loops_rejected = 0;  ///< by verification or by the consistency check [-]
  std::size_t optimisations = 0;
  std::uint64_t revision = 0;  ///< +1 whenever the corrected poses change
  double last_query_ms = 0.0, last_optimise_ms = 0.0;
  std::size_t queued = 0;  ///< keyframes waiting for the worker [-]
  /// Thread CPU time spent processing keyframes, in all [ms] (inline mode: inside the caller's track()).
  double cpu_ms = 0.0;
  double query_ms_total = 0.0, optimise_ms_total = 0.0;  ///< wall time over all keyframes [ms]
};

/// Corrected poses at one revision.
struct BackendSnapshot {
  std::uint64_t revision = 0;
  std::vector<std::int64_t> ids;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> raw;        ///< the VO's fixed_T_camera of each keyframe [m]
  std::vector<Eigen::Isometry3d> corrected;  ///< map_T_camera of each keyframe [m]
  /// Accepted loop edges as pairs of keyframe ids (for rviz).
  std::vector<std::pair<std::int64_t, std::int64_t>> loops;
  /// map_T_fixed: the correction of the newest keyframe (corrected * raw^-1), identity before any [m].
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
};

class Backend {
 public:
  enum class Severity { kInfo, kWarning, kError };
  using Log = std::function<void(Severity, const std::string&)>;

  /// `params`: the configuration's backend section. Loads params.vocabulary_file (an unreadable one is logged
  /// and disables loops by appearance; pose candidates still work).
  Backend(const BackendParams& params, bool inline_mode, Log log = Log());
  ~Backend();  ///< stops the worker (what is queued is dropped)

  /// True when a tracked frame at `fixed_T_camera` should become a keyframe (the back-end's keyframe rule,
  /// against the last keyframe handed over).
  bool wantsKeyframe(const Eigen::Isometry3d& fixed_T_camera) const;
  /// Hands a keyframe over. Never throws, never waits for an optimisation (inline mode: processes it now).
  void addKeyframe(KeyframeInput keyframe);
  /// Forgets everything (a clean restart of the VO).
  void reset();
  /// Waits until every queued keyframe is processed (the end of an offline run, before saving).
  void finish();

  BackendSnapshot snapshot() const;
  BackendStatus status() const;
  /// Every candidate verified so far, in order (may wait for the keyframe being processed).
  std::vector<LoopRecord> loops() const;
  /// map_T_fixed at keyframe `keyframe_id` (its corrected * raw^-1 at the newest revision); the newest keyframe's
  /// correction for a keyframe not processed yet (the worker will place it there), identity before any. Cheap:
  /// what the tracker asks on every frame.
  Eigen::Isometry3d correctionAt(std::int64_t keyframe_id) const;
  /// The graph in g2o's text format (PoseGraph::toG2o), node i = the i-th keyframe of snapshot().
  std::string poseGraphG2o() const;
  /// Per keyframe: "id stamp landmark_id ..." lines (both may wait for the keyframe being processed), the
  /// pose-to-landmark references beside the g2o file.
  std::string landmarkReferences() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kinect_vo
