#pragma once
// Types shared by the front-end, the pose estimator and their users: states, stages, per-frame results.

#include <array>
#include <string>

#include <Eigen/Geometry>

namespace kinect_vo {

enum class TrackingState {
  kTracking,   ///< pose estimated and integrated into the map
  kStatic,     ///< pose estimated but below the static gate: the previous pose is held
  kLost,       ///< no reliable estimate (too few matches or inliers, no depth): the previous pose is held (or
               ///< moved by an external motion prior when one is given); never integrated into the map
  kRecovered,  ///< first tracked frame after one or more LOST frames
  kRejected,   ///< the input itself was unusable (see `reason`): the previous pose is held (or moved by an
               ///< external motion prior); never integrated into the map
};
const char* toString(TrackingState state);

/// Stages timed per frame, in pipeline order. The front-end fills the first four, the estimator the rest.
enum Stage {
  kStageMask,
  kStageContrast,
  kStageCloud,
  kStageFeatures,
  kStageLocalModel,
  kStageMatch,
  kStageRansac,
  kStageIntegrate,
  kStageCount
};
const char* stageName(int stage);

/// What the exception being handled says (call only inside a catch block): its what() for a
/// std::exception, else "unknown exception". For the catch-alls that keep a thread alive.
std::string describeCurrentException();

using StageTimes = std::array<double, kStageCount>;  ///< [ms] per stage

struct FrameResult {
  TrackingState state = TrackingState::kLost;
  std::string reason;  ///< why a frame is LOST or REJECTED; empty otherwise
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();  ///< pose after this frame [m]
  int features = 0;                                                  ///< features with depth [-]
  int model_size = 0;                                                ///< landmarks in the local model [-]
  int matches = 0;                                                   ///< matches surviving the distance filter [-]
  int inliers = 0;                                                   ///< RANSAC inliers [-]
  int iterations = 0;                                                ///< RANSAC hypotheses [-]
  bool clahe_applied = false;
  double mask_fraction = 0.0;  ///< usable pixels [0..1]
  StageTimes stage_ms{};       ///< time per stage [ms]
  double total_ms = 0.0;       ///< front-end + estimator [ms]

  /// True when the pose came from this frame's own measurement (TRACKING, STATIC, RECOVERED).
  bool tracked() const {
    return state == TrackingState::kTracking || state == TrackingState::kStatic || state == TrackingState::kRecovered;
  }
};

}  // namespace kinect_vo
