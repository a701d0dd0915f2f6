#pragma once
// Two of the three map accumulators (METHOD.md 11.11): the landmark cloud with descriptors and the pose
// vector with per-pose landmark references; plus extraction of the local model that frames are matched to.

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace kinect_vo {

/// A 3D feature in the world (first camera) frame.
struct Landmark {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  ///< mean of all observations [m]
  int observations = 0;                                ///< observations merged into `position` [-]
  int seen = 0;                                        ///< frames whose local model offered it for matching [-]
  int matched = 0;                                     ///< frames that matched it as a RANSAC inlier [-]
  int last_frame = -1;                                 ///< index of the pose that last observed it [-]
  /// 0 marks a culled slot (see LandmarkMap::cullStale) that a later landmark will reuse.
  bool alive() const { return observations > 0; }
};

/// A camera pose in the world frame and the landmarks observed from it (for later graph optimisation).
struct PoseRecord {
  double stamp = 0.0;                                                ///< [s]
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();  ///< camera optical frame in world [m]
  /// Landmarks observed from this pose; emptied once the pose is culled (out of the local-model window and
  /// not a keyframe), since nothing reads it again.
  std::vector<int> landmark_ids;
};

/// The landmarks a frame is matched against: the ones observed from the last few poses.
struct LocalModel {
  std::vector<int> landmark_ids;        ///< index into the landmark map, one per row
  std::vector<Eigen::Vector3f> points;  ///< world position [m]
  cv::Mat descriptors;                  ///< one row per landmark (a copy; the map may grow meanwhile)
  int frames_used = 0;                  ///< poses the model was drawn from [-]

  std::size_t size() const { return landmark_ids.size(); }
};

struct LocalModelParams {
  /// Poses the local model is drawn from [-]: 1 is frame-to-frame; the thesis's real-time limit is 17.
  int frames = 17;
  /// Take every stride-th of the recent poses [-]: 17 poses with stride 2 span the last 33-35 frames.
  int stride = 2;
  /// Fuse repeated observations weighted by their inverse depth variance (1/z^4, the Kinect's noise grows
  /// with z^2) instead of the thesis's plain per-axis mean.
  bool depth_weighted_fusion = false;
  /// Besides the recent poses, add the landmarks of this many keyframes nearest to the predicted pose [-]
  /// (0: the thesis's purely recent model). Keyframes anchor the model to older, already-fused landmarks when
  /// the camera comes back to a view, instead of drifting with the last second of frames.
  int keyframes = 0;
  /// A pose becomes a keyframe when it is farther than both limits from every keyframe so far.
  double keyframe_angle_deg = 10.0;  ///< [deg]
  double keyframe_distance = 0.15;   ///< [m]
  /// Forget landmarks whose last observation has left the recent window and that no keyframe holds: no
  /// local model can offer them again. Without this the map grows by every unmatched feature of every
  /// frame, even while the camera revisits the same place; with it, it grows with the keyframes (new places).
  bool cull_stale = false;
  /// Only keyframes within this distance of the predicted pose (while lost: the held, or motion-prior-moved,
  /// pose) join the local model [m] (0: no limit; while lost then every keyframe). A dropout leaves the camera
  /// near where it was; a model from the whole map lets an identical place elsewhere (perceptual aliasing)
  /// capture the unguided matching after a gap or the recovery after a lost frame.
  double keyframe_radius = 0.0;
};

/// Landmark cloud (positions, latest descriptors, repeatability counts) and the pose vector.
class LandmarkMap {
 public:
  /// Adds a pose that observed the given features: each feature either updates the landmark it was matched
  /// to (`matched_landmark[i] >= 0`; position merged by running mean, descriptor replaced by the latest) or
  /// becomes a new landmark. `points_camera` [m] are in the camera frame of `world_T_camera`.
  /// A landmark matched by two features of one frame takes the first; the second becomes a new landmark.
  /// Returns the index of the new pose.
  /// With `depth_weighted`, observations are weighted by 1/z^4 (inverse depth variance) in the mean.
  int addPose(double stamp, const Eigen::Isometry3d& world_T_camera, const std::vector<Eigen::Vector3f>& points_camera,
              const cv::Mat& descriptors, const std::vector<int>& matched_landmark, bool depth_weighted = false);

  /// Builds the local model from the last `params.frames` poses taken every `params.stride`-th; each
  /// landmark appears once however many of those poses observed it. Counts `seen` for each.
  /// `predicted` (the camera pose expected for the frame to match) ranks keyframes when params.keyframes > 0;
  /// keyframes farther than `keyframe_radius` [m] from it are left out (the recent poses never are).
  void extractLocalModel(const LocalModelParams& params, LocalModel& model,
                         const Eigen::Isometry3d& predicted = Eigen::Isometry3d::Identity(),
                         double keyframe_radius = std::numeric_limits<double>::infinity());

  /// Marks pose `index` as a keyframe if it is far enough from all keyframes (see LocalModelParams).
  /// Returns true when it became one.
  bool considerKeyframe(int index, const LocalModelParams& params);
  const std::vector<int>& keyframes() const { return keyframes_; }

  /// Culls (see LocalModelParams::cull_stale) what the poses older than the last `window` poses hold.
  void cullStale(int window);

  void clear();

  /// Live landmarks (culled slots not counted).
  std::size_t landmarkCount() const { return static_cast<std::size_t>(live_landmarks_); }
  std::size_t poseCount() const { return poses_.size(); }
  /// All slots; skip those with !alive().
  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  const std::vector<PoseRecord>& poses() const { return poses_; }
  /// All descriptors, row i belongs to landmark i.
  const cv::Mat& descriptors() const { return descriptors_; }

 private:
  std::vector<Landmark> landmarks_;
  std::vector<Eigen::Vector3d> position_sums_;  // weighted sums keep the running mean exact over many observations
  std::vector<double> weight_sums_;
  cv::Mat descriptors_;
  std::vector<PoseRecord> poses_;
  std::vector<int> keyframes_;     // pose indices
  std::vector<int> free_slots_;    // culled landmark slots to reuse
  std::vector<bool> in_keyframe_;  // per landmark: observed from a keyframe
  long live_landmarks_ = 0;
  int culled_up_to_ = 0;               // poses below this index were culled already
  std::vector<int> last_model_stamp_;  // per landmark: extraction that last included it (dedup marker)
  int extraction_counter_ = 0;
  std::vector<int> updated_in_frame_;  // per landmark: pose index that last updated it
  std::vector<int> appended_rows_;     // addPose: feature rows that became new landmarks (scratch)
  std::vector<int> sort_scratch_;      // extractLocalModel: radix sort buffer
};

}  // namespace kinect_vo
