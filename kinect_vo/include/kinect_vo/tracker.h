#pragma once
// One run of the visual odometry from front-end results to poses in the fixed frame: the pose estimator,
// trajectory segments, the anchor of each segment, the camera mount, the restart rules, relocalisation in a
// loaded landmark map, the external motion prior, twist and covariance per frame, and the trajectory record.
// The pose estimator nodelet and kinect_vo_offline both drive it; they only convert, publish and write. No ROS;
// not thread-safe (one caller thread).
//
// Frames: the estimator gives world_T_camera, the camera optical frame in the segment's first camera frame. The
// segment's anchor (fixed_T_world) places that frame in the fixed frame (odom, or map with publish_map_to_odom):
// fixed_T_camera = anchor * world_T_camera, and the base is fixed_T_base = fixed_T_camera * camera_T_base. A clean
// start anchors at the mount base_T_camera (base_footprint -> camera optical frame), so the base starts at the
// fixed frame's origin and the first camera pose is the mount. Where no mount is known (no URDF offline, no TF
// in the graph after its timeout) both paths use planarMountFromParams(config.planar): a level camera
// planar.camera_height above the base (0 by default), so the fixed frame is z up either way.

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/tracking_types.h"
#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/vo_config.h"

namespace kinect_vo {

/// The run's settings beyond the estimator's VoConfig (the nodelet's covariance/*, trajectory/max_poses,
/// landmark_map_file and landmark_map/relocalise_frames parameters).
struct TrackerParams {
  double position_variance = 1e-4;     ///< [m^2] per axis while tracked
  double orientation_variance = 1e-4;  ///< [rad^2] per axis while tracked
  double lost_variance = 1e6;          ///< [m^2] and [rad^2] when the pose is not measured
  double recovered_factor = 100.0;     ///< [-] the tracked variances times this on a RECOVERED frame
  int trajectory_max_poses = 1000000;  ///< [-] poses the record keeps (the oldest go first); < 1 means 1000000
  std::string landmark_map_file;       ///< landmark PCD to localise in (empty: none); loaded on the first frame
  int relocalise_frames = 90;          ///< [-] frames to find the loaded map before a clean start without it
  std::string fixed_frame = "odom";    ///< the fixed frame's name, for messages and the trajectory's comment
  /// Stamps going backwards start a clean segment (a bag loop, a restarted clock: the graph). False: the frames'
  /// order is the truth and a wrong stamp is only a wrong stamp (kinect_vo_offline, which reads a dataset by
  /// index and keeps time running forward across --loops).
  bool restart_when_stamps_go_back = true;
  /// The back-end (config.backend.enabled) processes each keyframe inside track() instead of on its own
  /// lower-priority thread: deterministic runs (kinect_vo_offline --sequential, the graph's lock-step mode).
  bool backend_inline = false;
  /// The vocabulary the back-end loads when config.backend.vocabulary_file is empty (the caller knows where the
  /// package's config/loop_vocabulary.voc is; the core does not). Empty: loops by pose only.
  std::string default_vocabulary_file;
};

/// What one frame gave, in the fixed frame.
struct TrackedFrame {
  double stamp = 0.0;  ///< [s]
  FrameResult result;  ///< the estimator's result (world_T_camera in the segment's world)
  /// False for a frame refused before the estimator (reject()): only its status is worth reporting.
  bool estimated = false;
  /// False when the pose is not finite: then nothing was recorded and nothing may be published but the status.
  bool finite = false;
  Eigen::Isometry3d fixed_T_camera = Eigen::Isometry3d::Identity();  ///< camera optical frame [m]
  Eigen::Isometry3d fixed_T_base = Eigen::Isometry3d::Identity();    ///< base frame [m]
  /// Twist of the base in its own frame (REP-105) since the last tracked frame; zero when has_twist is false
  /// (this frame or no earlier one of the segment was tracked, or no time passed).
  bool has_twist = false;
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();   ///< [m/s]
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  ///< [rad/s]
  /// Diagonals of the pose and twist covariances (x y z roll pitch yaw) [m^2, rad^2 / (m/s)^2, (rad/s)^2].
  std::array<double, 6> pose_variance{}, twist_variance{};
  std::uint32_t segment = 0;           ///< trajectory segment of this frame [-]
  std::uint32_t frames_processed = 0;  ///< frames handed to the estimator so far [-]
  std::size_t landmarks = 0;           ///< landmarks in the estimator's map [-]
  /// A clean restart (new segment at the mount, record cleared) happened while handling this frame, and
  /// whether it was because the stamps went backwards.
  bool started_over = false;
  bool stamps_went_back = false;
  /// The back-end (all identity / -1 / false when it is off): this frame became keyframe `keyframe_id`, or
  /// hangs from it; map_T_fixed is the correction at this frame, map_T_camera = map_T_fixed * fixed_T_camera and
  /// map_T_base likewise (REP-105: map -> odom carries the correction, odom stays continuous).
  bool keyframe = false;
  std::int64_t keyframe_id = -1;
  Eigen::Isometry3d map_T_fixed = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d map_T_camera = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d map_T_base = Eigen::Isometry3d::Identity();
};

class Backend;

class Tracker {
 public:
  enum class Severity { kInfo, kWarning, kError };
  /// Where the run says what it did (restarts, relocalisation); the nodelet forwards to ROS logging.
  using Log = std::function<void(Severity, const std::string&)>;

  explicit Tracker(const VoConfig& config = VoConfig::defaults(), const TrackerParams& params = TrackerParams(),
                   Log log = Log());
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;

  /// The camera mount base_T_camera [m] for camera frame `camera_frame` (kept only as a name, e.g. for the
  /// trajectory's comment). A segment that started clean is anchored at it from now on.
  void setMount(const Eigen::Isometry3d& base_T_camera, const std::string& camera_frame);
  bool hasMount() const { return have_mount_; }
  const std::string& cameraFrame() const { return camera_frame_; }
  const Eigen::Isometry3d& mount() const { return mount_; }

  /// Estimates one frame (`features.stamp` [s]; a frame the front-end or the caller marked unusable comes back
  /// REJECTED or LOST). Stamps going backwards start a clean segment first (restart_when_stamps_go_back). Without a
  /// mount set, the planarMountFromParams(config.planar) one is used. `odom_T_base`, when given, is the base's own
  /// odometry at this frame (e.g. odom -> base_footprint from the wheels): its change since the previous frame that had
  /// one, through the mount, is the estimator's motion prior (PoseEstimator::estimate). Never throws: a
  /// failing estimator restarts the segment and the frame comes back REJECTED.
  TrackedFrame track(const FrameFeatures& features, const Eigen::Isometry3d* odom_T_base = nullptr);

  /// A frame refused before the estimator (no mount yet, a failure in the caller): REJECTED with `reason` at
  /// the current pose, nothing recorded. The stamp rule applies as in track().
  TrackedFrame reject(double stamp, const std::string& reason);

  /// A clean restart: a new segment at the mount, the record cleared ("reset requested", a failure).
  void reset(const std::string& why);
  /// New estimator settings. A run that has started continues from the current pose in a new segment (the
  /// landmark map starts over); before that, the estimator is just replaced.
  void reconfigure(const VoConfig& config);

  /// The trajectory record as TUM text (formatTumTrajectory): "kinect_vo trajectory: <camera frame> in
  /// <fixed frame>, segment N[ (the oldest K poses dropped at trajectory/max_poses)]: t tx ty tz qx qy qz qw".
  std::string trajectoryText() const;
  /// The record: fixed_T_camera of every frame with a finite pose since the last clean start (LOST and
  /// REJECTED frames hold the previous pose), the oldest dropped beyond trajectory_max_poses.
  const std::deque<TumPose>& trajectory() const { return trajectory_; }
  std::vector<TumPose> trajectoryPoses() const { return {trajectory_.begin(), trajectory_.end()}; }
  /// Oldest poses dropped from the record at trajectory_max_poses in this segment [-].
  std::uint64_t trajectoryDropped() const { return trajectory_dropped_; }

  /// The back-end, or null when config.backend.enabled is false.
  const Backend* backend() const;
  /// Waits for the back-end's queue (before saving); nothing without one.
  void finishBackend();
  /// The record with every pose re-expressed relative to its keyframe at the keyframe's corrected pose
  /// (map_T_camera); the same as trajectoryPoses() without a back-end.
  std::vector<TumPose> correctedTrajectoryPoses() const;
  /// correctedTrajectoryPoses() as TUM text ("... <camera frame> in map (corrected) ...").
  std::string correctedTrajectoryText() const;

  const VoConfig& config() const { return config_; }
  const TrackerParams& params() const { return params_; }
  const PoseEstimator& estimator() const { return *estimator_; }
  const LandmarkMap& map() const { return estimator_->map(); }
  /// The keyframe each pose of trajectory() hangs from (-1: none, the back-end is off), in the same order.
  const std::deque<std::int64_t>& trajectoryKeyframes() const { return trajectory_keyframes_; }
  /// fixed_T_world of the current segment [m].
  const Eigen::Isometry3d& anchor() const { return anchor_; }
  std::uint32_t segment() const { return segment_; }
  std::uint32_t framesProcessed() const { return processed_; }
  bool relocalising() const { return relocalising_; }

 private:
  // keep_pose: the new segment continues from the current pose; else a clean start at the mount.
  void restart(bool keep_pose, const std::string& why);
  // Applies the stamp rule; true when it restarted.
  bool checkStamp(double stamp);
  void loadLandmarkMap(const CameraModel& camera);
  bool motionPrior(const Eigen::Isometry3d* odom_T_base, Eigen::Isometry3d& previous_camera_T_camera);
  TrackedFrame output(double stamp, const FrameResult& result, const FrameFeatures* features);
  // A REJECTED result holding the current pose, for input refused before or by the estimator.
  FrameResult rejectedResult(const std::string& reason) const;
  // The frame's result with the run's counters, and the restart flags, which it takes (they are reported once).
  TrackedFrame frameState(double stamp, const FrameResult& result);
  void say(Severity severity, const std::string& text) const;
  // Hands the frame to the back-end when its rule wants a keyframe, and fills the frame's back-end fields.
  void feedBackend(const FrameFeatures* features, TrackedFrame& out);
  void startBackend();

  VoConfig config_;
  TrackerParams params_;
  Log log_;
  std::unique_ptr<PoseEstimator> estimator_;
  Eigen::Isometry3d anchor_, mount_;
  bool anchor_at_mount_ = true;  // a clean start: the anchor follows the mount
  bool have_mount_ = false;
  std::string camera_frame_;
  std::uint32_t segment_ = 0, processed_ = 0;
  bool have_last_stamp_ = false;
  double last_stamp_ = 0.0;
  bool started_over_ = false, stamps_went_back_ = false;  // since the last output
  std::deque<TumPose> trajectory_;
  std::uint64_t trajectory_dropped_ = 0;
  bool have_previous_base_ = false;  // the last tracked frame's base, for the twist
  Eigen::Isometry3d previous_base_ = Eigen::Isometry3d::Identity();
  double previous_base_stamp_ = 0.0;
  bool have_odom_base_ = false;  // the base's odometry at the previous frame that had one
  Eigen::Isometry3d odom_base_ = Eigen::Isometry3d::Identity();
  bool prior_announced_ = false;
  bool landmark_map_tried_ = false, relocalising_ = false;
  int relocalise_attempts_ = 0;
  // The back-end (null when config.backend.enabled is false), the next keyframe's id, and per pose of the record
  // the keyframe it hangs from and its pose relative to that keyframe's raw pose.
  std::unique_ptr<Backend> backend_;
  std::int64_t next_keyframe_id_ = 0;
  std::int64_t current_keyframe_ = -1;
  Eigen::Isometry3d current_keyframe_raw_ = Eigen::Isometry3d::Identity();
  std::deque<std::int64_t> trajectory_keyframes_;
  std::deque<Eigen::Isometry3d> trajectory_keyframe_T_camera_;
};

/// `pose` as it comes out of a geometry_msgs/Pose and back: the graph publishes fixed_T_camera with the
/// rotation as Eigen::Quaterniond(linear).normalized() and the map server rebuilds it (octomap_sink's
/// conversions::toIsometry: the quaternion divided by its norm, then toRotationMatrix). The offline map stage
/// inserts at this pose, so both paths ray-cast from bit-identical poses.
Eigen::Isometry3d throughPoseMessage(const Eigen::Isometry3d& pose);

}  // namespace kinect_vo
