#include "kinect_vo/tracker.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "kinect_vo/backend.h"
#include "kinect_vo/landmark_io.h"

namespace kinect_vo {

namespace {

constexpr double kSeedMinDepth = 0.1;  // [m] the nearest loaded landmark in front of the seed frame

std::string formatted(const char* format, double a, double b, double c) {
  char text[160];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

}  // namespace

Eigen::Isometry3d throughPoseMessage(const Eigen::Isometry3d& pose) {
  // Publisher side (kinect_vo convert::toMsg): the rotation as a normalised quaternion, the translation as is.
  const Eigen::Quaterniond published = Eigen::Quaterniond(pose.linear()).normalized();
  // Receiver side (octomap_sink conversions::toIsometry): the four numbers, divided by their norm once more.
  Eigen::Quaterniond received(published.w(), published.x(), published.y(), published.z());
  received.coeffs() /= received.norm();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = received.toRotationMatrix();
  out.translation() = Eigen::Vector3d(pose.translation().x(), pose.translation().y(), pose.translation().z());
  return out;
}

Tracker::Tracker(const VoConfig& config, const TrackerParams& params, Log log)
    : config_(config), params_(params), log_(std::move(log)), estimator_(new PoseEstimator(config)) {
  if (params_.trajectory_max_poses < 1) {
    say(Severity::kWarning,
        "trajectory/max_poses " + std::to_string(params_.trajectory_max_poses) + " is not positive: using 1000000");
    params_.trajectory_max_poses = 1000000;
  }
  mount_ = anchor_ = planarMountFromParams(config_.planar);
  if (config_.backend.enabled) startBackend();
}

Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

void Tracker::startBackend() {
  BackendParams backend = config_.backend;
  if (backend.vocabulary_file.empty()) backend.vocabulary_file = params_.default_vocabulary_file;
  // The back-end logs through a copy of the log (a Tracker may be moved; the copy stays valid).
  const Log log = log_;
  backend_ =
      std::make_unique<Backend>(backend, params_.backend_inline, [log](Backend::Severity s, const std::string& t) {
        if (log)
          log(s == Backend::Severity::kInfo      ? Severity::kInfo
              : s == Backend::Severity::kWarning ? Severity::kWarning
                                                 : Severity::kError,
              t);
      });
  current_keyframe_ = -1;
}

void Tracker::say(Severity severity, const std::string& text) const {
  if (log_) log_(severity, text);
}

void Tracker::setMount(const Eigen::Isometry3d& base_T_camera, const std::string& camera_frame) {
  mount_ = base_T_camera;
  camera_frame_ = camera_frame;
  have_mount_ = true;
  if (anchor_at_mount_) anchor_ = mount_;
}

void Tracker::restart(bool keep_pose, const std::string& why) {
  if (keep_pose) {
    // The new segment's world frame is the camera's current pose, so the published pose does not jump.
    anchor_ = anchor_ * estimator_->pose();
    anchor_at_mount_ = false;
  } else {
    anchor_at_mount_ = true;
    anchor_ = mount_;
    trajectory_.clear();
    trajectory_keyframes_.clear();
    trajectory_keyframe_T_camera_.clear();
    trajectory_dropped_ = 0;
    // A clean start forgets the graph too: the new segment's poses have nothing to do with the old ones.
    if (backend_) backend_->reset();
    current_keyframe_ = -1;
    have_previous_base_ = false;
    started_over_ = true;
  }
  relocalising_ = false;
  have_odom_base_ = false;
  estimator_.reset(new PoseEstimator(config_));
  ++segment_;
  say(Severity::kWarning,
      why + ": new trajectory segment " + std::to_string(segment_) +
          (keep_pose ? " continuing from the current pose (the landmark map starts over)" : " at the origin"));
}

void Tracker::reset(const std::string& why) { restart(false, why); }

void Tracker::reconfigure(const VoConfig& config) {
  const bool had_backend = config_.backend.enabled;
  config_ = config;
  // The back-end goes on across a reconfiguration (the pose continues); switching it on or off starts or ends it.
  if (config_.backend.enabled && !had_backend) {
    startBackend();
  } else if (!config_.backend.enabled && had_backend) {
    backend_.reset();
    current_keyframe_ = -1;
  }
  if (!have_mount_) mount_ = planarMountFromParams(config_.planar);
  // The core has no setters: a new estimator, anchored at the current pose (this runs between two frames).
  if (estimator_->initialised())
    restart(true, "reconfigured");
  else
    estimator_.reset(new PoseEstimator(config_));
}

bool Tracker::checkStamp(double stamp) {
  bool went_back = false;
  if (params_.restart_when_stamps_go_back && have_last_stamp_ && stamp < last_stamp_) {
    std::ostringstream why;
    why << "stamps went back by " << (last_stamp_ - stamp) << " s (bag loop or restarted clock)";
    restart(false, why.str());
    stamps_went_back_ = went_back = true;
  }
  have_last_stamp_ = true;
  last_stamp_ = stamp;
  return went_back;
}

void Tracker::loadLandmarkMap(const CameraModel& camera) {
  landmark_map_tried_ = true;
  SavedLandmarks saved;
  const std::string error = loadLandmarks(params_.landmark_map_file, saved);
  if (!error.empty()) {
    say(Severity::kError, "cannot load the landmark map: " + error + "; starting without it");
    return;
  }
  // The loaded landmarks are in the fixed frame. The estimator's world becomes a camera frame that sees all of
  // them in front (a seed point needs positive depth; the fixed frame's z is up, not a viewing direction): the
  // camera at the mount, moved back along its optical axis as far as the nearest landmark needs.
  double nearest = 0.0;
  for (const Eigen::Vector3f& p : saved.positions)
    nearest = std::min(nearest, (mount_.inverse() * p.cast<double>()).z() - kSeedMinDepth);
  const Eigen::Isometry3d fixed_T_seed = mount_ * Eigen::Translation3d(0.0, 0.0, nearest);
  const Eigen::Isometry3d seed_T_fixed = fixed_T_seed.inverse();
  SavedLandmarks in_seed = saved;
  for (Eigen::Vector3f& p : in_seed.positions) p = (seed_T_fixed * p.cast<double>()).cast<float>();
  FrameFeatures seed;
  seedFrameFromLandmarks(in_seed, camera, 0.0, seed);
  const FrameResult r = estimator_->estimate(seed);
  if (r.state != TrackingState::kTracking) {
    say(Severity::kError, "the landmark map " + params_.landmark_map_file + " (" + std::to_string(saved.size()) +
                              " landmarks) cannot seed the estimator (" + r.reason + "): starting without it");
    estimator_.reset(new PoseEstimator(config_));
    return;
  }
  anchor_ = fixed_T_seed;
  anchor_at_mount_ = false;
  relocalising_ = true;
  relocalise_attempts_ = 0;
  say(Severity::kInfo, "loaded " + std::to_string(saved.size()) + " landmarks from " + params_.landmark_map_file +
                           ": localising in that map");
}

bool Tracker::motionPrior(const Eigen::Isometry3d* odom_T_base, Eigen::Isometry3d& previous_camera_T_camera) {
  if (odom_T_base == nullptr) return false;
  const bool had = have_odom_base_;
  const Eigen::Isometry3d previous = odom_base_;
  odom_base_ = *odom_T_base;
  have_odom_base_ = true;
  if (!had) return false;
  if (!prior_announced_) {
    prior_announced_ = true;
    say(Severity::kInfo, "using the base's odometry as the motion guess on frames the camera cannot measure");
  }
  previous_camera_T_camera = mount_.inverse() * (previous.inverse() * *odom_T_base) * mount_;
  return true;
}

TrackedFrame Tracker::reject(double stamp, const std::string& reason) {
  checkStamp(stamp);
  return frameState(stamp, rejectedResult(reason));
}

FrameResult Tracker::rejectedResult(const std::string& reason) const {
  FrameResult result;
  result.state = TrackingState::kRejected;
  result.reason = reason;
  result.world_T_camera = estimator_->pose();
  return result;
}

TrackedFrame Tracker::frameState(double stamp, const FrameResult& result) {
  TrackedFrame out;
  out.stamp = stamp;
  out.result = result;
  out.segment = segment_;
  out.frames_processed = processed_;
  out.landmarks = estimator_->map().landmarkCount();
  out.started_over = started_over_;
  out.stamps_went_back = stamps_went_back_;
  started_over_ = stamps_went_back_ = false;
  return out;
}

TrackedFrame Tracker::track(const FrameFeatures& features, const Eigen::Isometry3d* odom_T_base) {
  const double stamp = features.stamp;
  checkStamp(stamp);
  if (!landmark_map_tried_ && !params_.landmark_map_file.empty() && features.camera.validate().empty())
    loadLandmarkMap(features.camera);

  Eigen::Isometry3d prior;
  const bool have_prior = motionPrior(odom_T_base, prior);
  // Planar mode: the floor is the fixed frame's z = 0 plane, the mount is the URDF's.
  estimator_->setPlanarFrames(anchor_, mount_);
  FrameResult result;
  try {
    result = estimator_->estimate(features, have_prior ? &prior : nullptr);
  } catch (...) {
    // Never expected (the core reports bad input as REJECTED); a clean restart beats ending the run.
    const std::string what = describeCurrentException();
    say(Severity::kError, formatted("estimator failed on the frame at %.3f: ", stamp, 0, 0) + what);
    restart(false, "estimator failure");
    result = rejectedResult("estimator failed: " + what);
  }
  ++processed_;
  if (relocalising_) {
    if (result.tracked()) {
      relocalising_ = false;
      const Eigen::Vector3d t = result.world_T_camera.translation();
      say(Severity::kInfo,
          formatted("localised in the loaded landmark map: camera at (%.3f, %.3f, %.3f) m in ", t.x(), t.y(), t.z()) +
              params_.fixed_frame);
    } else if (++relocalise_attempts_ >= params_.relocalise_frames) {
      restart(false, "no match with the loaded landmark map in " + std::to_string(relocalise_attempts_) + " frames");
      result.world_T_camera = estimator_->pose();
    }
  }
  return output(stamp, result, &features);
}

TrackedFrame Tracker::output(double stamp, const FrameResult& result, const FrameFeatures* features) {
  TrackedFrame out = frameState(stamp, result);
  out.estimated = true;
  out.fixed_T_camera = anchor_ * result.world_T_camera;
  out.fixed_T_base = out.fixed_T_camera * mount_.inverse();
  out.finite = out.fixed_T_camera.matrix().allFinite() && out.fixed_T_base.matrix().allFinite();
  // A non-finite pose is never recorded nor differentiated; its covariance says "unknown".
  const bool tracked = result.tracked() && out.finite;
  double position = params_.lost_variance, orientation = params_.lost_variance;
  if (tracked && estimator_->initialised()) {
    const double factor = result.state == TrackingState::kRecovered ? params_.recovered_factor : 1.0;
    position = params_.position_variance * factor;
    orientation = params_.orientation_variance * factor;
  }
  for (int i = 0; i < 6; ++i) {
    const double v = i < 3 ? position : orientation;
    out.pose_variance[i] = v;
    // Velocities come from two poses, so they are good only when the pose is.
    out.twist_variance[i] = tracked && have_previous_base_ ? 2.0 * v : params_.lost_variance;
  }
  if (!out.finite) return out;

  if (backend_) feedBackend(features, out);
  trajectory_.push_back(
      {stamp, out.fixed_T_camera.translation(), Eigen::Quaterniond(out.fixed_T_camera.linear()).normalized()});
  trajectory_keyframes_.push_back(out.keyframe_id);
  trajectory_keyframe_T_camera_.push_back(current_keyframe_raw_.inverse() * out.fixed_T_camera);
  if (static_cast<int64_t>(trajectory_.size()) > params_.trajectory_max_poses) {
    if (trajectory_dropped_ == 0)
      say(Severity::kWarning, "trajectory/max_poses " + std::to_string(params_.trajectory_max_poses) +
                                  " reached: the record keeps only the newest poses from now on");
    trajectory_.pop_front();
    trajectory_keyframes_.pop_front();
    trajectory_keyframe_T_camera_.pop_front();
    ++trajectory_dropped_;
  }

  const double dt = stamp - previous_base_stamp_;
  if (tracked && have_previous_base_ && dt > 1e-6) {
    // Twist in the child frame (REP-105 / nav_msgs): the base's motion since the last tracked frame.
    const Eigen::Isometry3d delta = previous_base_.inverse() * out.fixed_T_base;
    const Eigen::AngleAxisd rotation(delta.linear());
    const Eigen::Vector3d v = delta.translation() / dt, w = rotation.axis() * rotation.angle() / dt;
    if (v.allFinite() && w.allFinite()) {
      out.has_twist = true;
      out.linear_velocity = v;
      out.angular_velocity = w;
    }
  }
  if (tracked) {
    have_previous_base_ = true;
    previous_base_ = out.fixed_T_base;
    previous_base_stamp_ = stamp;
  }
  return out;
}

void Tracker::feedBackend(const FrameFeatures* features, TrackedFrame& out) {
  // Only a pose the estimator integrated into its map has landmark ids (TRACKING, RECOVERED; a STATIC frame holds
  // the previous pose and adds nothing).
  const FrameResult& result = out.result;
  const bool integrated = result.state == TrackingState::kTracking || result.state == TrackingState::kRecovered;
  const auto& poses = estimator_->map().poses();
  if (features && integrated && !poses.empty() && poses.back().stamp == out.stamp &&
      backend_->wantsKeyframe(out.fixed_T_camera)) {
    KeyframeInput keyframe;
    keyframe.frame.id = next_keyframe_id_++;
    keyframe.frame.stamp = out.stamp;
    keyframe.frame.camera = features->camera;
    keyframe.frame.features = features->features;
    keyframe.frame.features.descriptors = features->features.descriptors.clone();  // the front-end reuses its buffers
    keyframe.frame.world_T_camera = out.fixed_T_camera;
    keyframe.segment = segment_;
    keyframe.landmark_ids = poses.back().landmark_ids;
    keyframe.inliers = result.inliers;
    current_keyframe_ = keyframe.frame.id;
    current_keyframe_raw_ = out.fixed_T_camera;
    backend_->addKeyframe(std::move(keyframe));
    out.keyframe = true;
  }
  out.keyframe_id = current_keyframe_;
  if (current_keyframe_ < 0) return;
  out.map_T_fixed = backend_->correctionAt(current_keyframe_);
  out.map_T_camera = out.map_T_fixed * out.fixed_T_camera;
  out.map_T_base = out.map_T_fixed * out.fixed_T_base;
}

const Backend* Tracker::backend() const { return backend_.get(); }

void Tracker::finishBackend() {
  if (backend_) backend_->finish();
}

std::vector<TumPose> Tracker::correctedTrajectoryPoses() const {
  if (!backend_) return trajectoryPoses();
  const BackendSnapshot snapshot = backend_->snapshot();
  auto correction = [&](std::size_t i) { return snapshot.corrected[i] * snapshot.raw[i].inverse(); };
  std::vector<TumPose> out;
  out.reserve(trajectory_.size());
  for (std::size_t k = 0; k < trajectory_.size(); ++k) {
    const TumPose& raw = trajectory_[k];
    const std::int64_t id = trajectory_keyframes_[k];
    const auto it = std::lower_bound(snapshot.ids.begin(), snapshot.ids.end(), id);
    Eigen::Isometry3d map_T_camera;
    if (id >= 0 && it != snapshot.ids.end() && *it == id) {
      // Re-expressed relative to its keyframe, at the keyframe's corrected pose: corrected * keyframe_T_camera.
      const std::size_t i = static_cast<std::size_t>(it - snapshot.ids.begin());
      map_T_camera = snapshot.corrected[i] * trajectory_keyframe_T_camera_[k];
      // Between two keyframes the correction is blended towards the next keyframe's by time, so the corrected
      // trajectory does not jump where the next keyframe takes over (the jump would be RPE the VO never made).
      // At the keyframe itself the blend is 0: its corrected pose exactly.
      if (i + 1 < snapshot.ids.size() && snapshot.stamps[i + 1] > snapshot.stamps[i] &&
          raw.stamp > snapshot.stamps[i]) {
        const double alpha =
            std::min(1.0, (raw.stamp - snapshot.stamps[i]) / (snapshot.stamps[i + 1] - snapshot.stamps[i]));
        const Eigen::Isometry3d a = correction(i), b = correction(i + 1);
        Eigen::Isometry3d blended = Eigen::Isometry3d::Identity();
        blended.linear() =
            Eigen::Quaterniond(a.linear()).slerp(alpha, Eigen::Quaterniond(b.linear())).toRotationMatrix();
        blended.translation() = (1.0 - alpha) * a.translation() + alpha * b.translation();
        map_T_camera = blended * (snapshot.raw[i] * trajectory_keyframe_T_camera_[k]);
      }
    } else {
      // Before the first keyframe, or one the back-end has not processed: the newest correction.
      Eigen::Isometry3d fixed_T_camera = Eigen::Isometry3d::Identity();
      fixed_T_camera.linear() = raw.orientation.toRotationMatrix();
      fixed_T_camera.translation() = raw.position;
      map_T_camera = (id >= 0 ? snapshot.correction : Eigen::Isometry3d::Identity()) * fixed_T_camera;
    }
    out.push_back({raw.stamp, map_T_camera.translation(), Eigen::Quaterniond(map_T_camera.linear()).normalized()});
  }
  return out;
}

std::string Tracker::correctedTrajectoryText() const {
  std::ostringstream comment;
  comment << "kinect_vo trajectory: " << (camera_frame_.empty() ? "camera optical frame" : camera_frame_)
          << " in map (corrected by the back-end), segment " << segment_;
  if (trajectory_dropped_ > 0)
    comment << " (the oldest " << trajectory_dropped_ << " poses dropped at trajectory/max_poses)";
  comment << ": t tx ty tz qx qy qz qw";
  return formatTumTrajectory(comment.str(), correctedTrajectoryPoses());
}

std::string Tracker::trajectoryText() const {
  std::ostringstream comment;
  comment << "kinect_vo trajectory: " << (camera_frame_.empty() ? "camera optical frame" : camera_frame_) << " in "
          << params_.fixed_frame << ", segment " << segment_;
  if (trajectory_dropped_ > 0)
    comment << " (the oldest " << trajectory_dropped_ << " poses dropped at trajectory/max_poses)";
  comment << ": t tx ty tz qx qy qz qw";
  return formatTumTrajectory(comment.str(), trajectoryPoses());
}

}  // namespace kinect_vo
