#pragma once
// The visual odometry front to back: mask, contrast, cloud, features, frame-to-local-model matching,
// RANSAC, static gating, and the landmark map. No ROS; one instance per camera; not thread-safe.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "kinect_vo/contrast.h"
#include "kinect_vo/features.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/rgbd_frame.h"
#include "kinect_vo/rigid_ransac.h"
#include "kinect_vo/vo_config.h"

namespace kinect_vo {

enum class TrackingState {
  kTracking,   ///< pose estimated and integrated into the map
  kStatic,     ///< pose estimated but below the static gate: the previous pose is held
  kLost,       ///< no reliable estimate (too few matches or inliers): the previous pose is held
  kRecovered,  ///< first tracked frame after one or more LOST frames
  kRejected,   ///< the input itself was unusable (see `reason`): the previous pose is held
};
const char* toString(TrackingState state);

/// Stages timed per frame, in pipeline order.
enum Stage { kStageMask, kStageContrast, kStageCloud, kStageFeatures, kStageLocalModel, kStageMatch,
             kStageRansac, kStageIntegrate, kStageCount };
const char* stageName(int stage);

struct FrameResult {
  TrackingState state = TrackingState::kLost;
  std::string reason;              ///< why a frame is LOST or REJECTED; empty otherwise
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();  ///< pose after this frame [m]
  int features = 0;                ///< features with depth [-]
  int model_size = 0;              ///< landmarks in the local model [-]
  int matches = 0;                 ///< matches surviving the distance filter [-]
  int inliers = 0;                 ///< RANSAC inliers [-]
  int iterations = 0;              ///< RANSAC hypotheses [-]
  bool clahe_applied = false;
  double mask_fraction = 0.0;      ///< usable pixels [0..1]
  std::array<double, kStageCount> stage_ms{};  ///< time per stage [ms]
  double total_ms = 0.0;           ///< whole process() call [ms]

  /// True when the pose came from this frame's own measurement (TRACKING, STATIC, RECOVERED).
  bool tracked() const {
    return state == TrackingState::kTracking || state == TrackingState::kStatic ||
           state == TrackingState::kRecovered;
  }
};

class VisualOdometry {
 public:
  explicit VisualOdometry(const VoConfig& config = VoConfig::defaults());

  /// Processes one frame and returns its state and pose. Never throws on bad input: an unusable frame comes
  /// back REJECTED with a reason, and the pose stays where it was.
  FrameResult process(const RgbdFrame& frame);

  /// Forgets the map and the pose; the next good frame starts a new trajectory at identity.
  void reset();

  const VoConfig& config() const { return config_; }
  const LandmarkMap& map() const { return map_; }
  const Eigen::Isometry3d& pose() const { return pose_; }
  bool initialised() const { return map_.poseCount() > 0; }

  /// The organised cloud of the last processed frame (CV_32FC3, optical frame [m], NaN invalid).
  const cv::Mat& lastCloud() const { return cloud_; }
  /// The features of the last processed frame.
  const FeatureSet& lastFeatures() const { return features_; }

 private:
  VoConfig config_;
  ContrastEnhancer contrast_;
  FeatureExtractor extractor_;
  RigidRansac ransac_;
  LandmarkMap map_;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
  bool lost_ = false;

  // Per-frame buffers kept between frames to avoid reallocations.
  cv::Mat mask_, gray_, cloud_;
  FeatureSet features_;
  LocalModel model_;
  std::vector<DescriptorMatch> matches_;
  std::vector<Eigen::Vector3f> src_, dst_;
  std::vector<int> matched_landmark_;
};

}  // namespace kinect_vo
