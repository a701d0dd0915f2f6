// The tracker (one run): poses through the anchor and the mount, the restart rules, relocalisation in a loaded
// landmark map, the motion prior through the mount, twist and covariance, the trajectory record and its cap.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_io.h"
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/tracker.h"
#include "synthetic_scene.h"

using namespace kinect_vo;

namespace {

// A camera 0.3 m up and 0.1 m forward of the base, tilted down by 10 degrees: nothing about it is special.
Eigen::Isometry3d someMount() {
  PlanarParams p;
  p.camera_height = 0.3;
  p.camera_pitch_deg = 10.0;
  Eigen::Isometry3d mount = planarMountFromParams(p);
  mount.translation().x() = 0.1;
  return mount;
}

RgbdFrame withoutDepth(RgbdFrame frame) {
  frame.depth.setTo(0.0f);
  return frame;
}

// The front-end once per frame, so the tests feed the tracker what the nodelet gets.
class Feeder {
 public:
  explicit Feeder(const VoConfig& config = VoConfig::defaults()) : frontend_(config) {}
  const FrameFeatures& operator()(const RgbdFrame& frame) {
    frontend_.process(frame, features_);
    return features_;
  }

 private:
  FeatureFrontend frontend_;
  FrameFeatures features_;
};

struct Messages {
  std::vector<std::pair<Tracker::Severity, std::string>> said;
  Tracker::Log log() {
    return [this](Tracker::Severity s, const std::string& text) { said.emplace_back(s, text); };
  }
  int count(Tracker::Severity s, const std::string& needle) const {
    int n = 0;
    for (const auto& m : said) n += m.first == s && m.second.find(needle) != std::string::npos;
    return n;
  }
};

double maxDifference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

}  // namespace

TEST(Tracker, PosesAreTheEstimatorsThroughTheAnchorAtTheMount) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(10);
  Feeder feed, reference_feed;
  Tracker tracker;
  tracker.setMount(someMount(), "camera_rgb_optical_frame");
  PoseEstimator reference;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const TrackedFrame t = tracker.track(feed(frames[i]));
    const FrameResult r = reference.estimate(reference_feed(frames[i]));
    ASSERT_TRUE(t.result.tracked()) << i << ": " << t.result.reason;
    EXPECT_TRUE(t.estimated && t.finite);
    // The same estimate, only placed in the fixed frame: relative motions are untouched.
    EXPECT_LT(maxDifference(t.result.world_T_camera, r.world_T_camera), 1e-12) << i;
    EXPECT_LT(maxDifference(t.fixed_T_camera, someMount() * r.world_T_camera), 1e-12) << i;
    EXPECT_LT(maxDifference(t.fixed_T_base, t.fixed_T_camera * someMount().inverse()), 1e-12) << i;
    EXPECT_EQ(t.segment, 0u);
    EXPECT_EQ(t.frames_processed, i + 1);
  }
  ASSERT_EQ(tracker.trajectory().size(), frames.size());
  // A clean start: the base at the origin, the first camera pose is the mount.
  const TumPose& first = tracker.trajectory().front();
  EXPECT_LT((first.position - someMount().translation()).norm(), 1e-12);
  EXPECT_LT(first.orientation.angularDistance(Eigen::Quaterniond(someMount().linear())), 1e-9);
  EXPECT_DOUBLE_EQ(first.stamp, frames[0].stamp);
}

TEST(Tracker, StampsGoingBackStartACleanSegmentAtTheMount) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(6);
  Feeder feed;
  Messages messages;
  Tracker tracker(VoConfig::defaults(), TrackerParams(), messages.log());
  tracker.setMount(someMount(), "camera");
  for (int i = 0; i < 5; ++i) ASSERT_FALSE(tracker.track(feed(frames[i])).started_over);
  ASSERT_EQ(tracker.trajectory().size(), 5u);
  RgbdFrame looped = frames[5];
  looped.stamp = frames[1].stamp;  // a bag loop: time goes back
  const TrackedFrame t = tracker.track(feed(looped));
  EXPECT_TRUE(t.started_over);
  EXPECT_TRUE(t.stamps_went_back);
  EXPECT_EQ(t.segment, 1u);
  EXPECT_TRUE(t.result.tracked());
  // A new estimator: its first frame is its world origin, so the camera is back at the mount.
  EXPECT_LT(maxDifference(t.fixed_T_camera, someMount()), 1e-12);
  EXPECT_LT(maxDifference(t.fixed_T_base, Eigen::Isometry3d::Identity()), 1e-12);
  EXPECT_FALSE(t.has_twist);
  ASSERT_EQ(tracker.trajectory().size(), 1u);  // the record starts over with the segment
  EXPECT_DOUBLE_EQ(tracker.trajectory().front().stamp, frames[1].stamp);
  EXPECT_EQ(messages.count(Tracker::Severity::kWarning, "stamps went back"), 1);
  // Equal stamps are not "backwards".
  EXPECT_FALSE(tracker.track(feed(looped)).started_over);

  // The offline runner keeps the dataset's order: a wrong stamp is only a wrong stamp.
  TrackerParams in_order;
  in_order.restart_when_stamps_go_back = false;
  Tracker offline(VoConfig::defaults(), in_order);
  for (int i = 0; i < 5; ++i) offline.track(feed(frames[i]));
  const TrackedFrame kept = offline.track(feed(looped));
  EXPECT_FALSE(kept.started_over || kept.stamps_went_back);
  EXPECT_EQ(kept.segment, 0u);
  EXPECT_EQ(offline.trajectory().size(), 6u);
}

TEST(Tracker, ResetStartsOverAndReconfigureContinuesFromTheCurrentPose) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(8);
  Feeder feed;
  Tracker tracker;
  tracker.setMount(someMount(), "camera");
  // Before any frame, reconfiguring only replaces the estimator.
  tracker.reconfigure(VoConfig::defaults());
  EXPECT_EQ(tracker.segment(), 0u);
  TrackedFrame last;
  for (int i = 0; i < 4; ++i) last = tracker.track(feed(frames[i]));
  ASSERT_TRUE(last.result.tracked());

  VoConfig other = VoConfig::defaults();
  other.ransac.inlier_threshold *= 1.5;
  tracker.reconfigure(other);
  EXPECT_EQ(tracker.segment(), 1u);
  EXPECT_EQ(tracker.config().ransac.inlier_threshold, other.ransac.inlier_threshold);
  EXPECT_LT(maxDifference(tracker.anchor(), last.fixed_T_camera), 1e-12);
  // The next frame is the new estimator's origin: the published pose does not jump, the record goes on.
  const TrackedFrame next = tracker.track(feed(frames[4]));
  EXPECT_FALSE(next.started_over);
  EXPECT_LT(maxDifference(next.fixed_T_camera, last.fixed_T_camera), 1e-12);
  EXPECT_EQ(tracker.trajectory().size(), 5u);
  // The twist still comes from the last tracked frame before the reconfiguration.
  EXPECT_TRUE(next.has_twist);

  tracker.reset("reset requested");
  EXPECT_EQ(tracker.segment(), 2u);
  EXPECT_TRUE(tracker.trajectory().empty());
  EXPECT_LT(maxDifference(tracker.anchor(), someMount()), 1e-12);
  const TrackedFrame after = tracker.track(feed(frames[5]));
  EXPECT_TRUE(after.started_over);  // reported with the first frame after it
  EXPECT_FALSE(after.stamps_went_back);
  EXPECT_LT(maxDifference(after.fixed_T_camera, someMount()), 1e-12);
  EXPECT_FALSE(after.has_twist);
}

TEST(Tracker, RejectedFramesHoldThePoseAndRecordNothing) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(3);
  Feeder feed;
  Tracker tracker;
  tracker.track(feed(frames[0]));
  tracker.track(feed(frames[1]));
  const TrackedFrame r = tracker.reject(frames[2].stamp, "waiting for the transform");
  EXPECT_EQ(r.result.state, TrackingState::kRejected);
  EXPECT_EQ(r.result.reason, "waiting for the transform");
  EXPECT_FALSE(r.estimated);
  EXPECT_EQ(r.frames_processed, 2u);
  EXPECT_EQ(tracker.trajectory().size(), 2u);
  EXPECT_LT(maxDifference(r.result.world_T_camera, tracker.estimator().pose()), 1e-15);
  // The stamp rule holds for refused frames too.
  EXPECT_TRUE(tracker.reject(frames[0].stamp, "again").stamps_went_back);
  EXPECT_EQ(tracker.segment(), 1u);
}

TEST(Tracker, TwistOfTheBaseInItsOwnFrameAndCovariances) {
  // slowMotionFrames: 15 mm along optical x and 5 mm along optical z per frame at 30 Hz.
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(8);
  const Eigen::Isometry3d mount = planarMountFromParams(PlanarParams());  // optical z -> base x, x -> -y
  Feeder feed;
  TrackerParams params;
  params.position_variance = 2e-4;
  params.orientation_variance = 3e-4;
  params.lost_variance = 1e5;
  params.recovered_factor = 10.0;
  Tracker tracker(VoConfig::defaults(), params);
  tracker.setMount(mount, "camera");

  const TrackedFrame first = tracker.track(feed(frames[0]));
  ASSERT_TRUE(first.result.tracked());
  EXPECT_FALSE(first.has_twist);
  EXPECT_EQ(first.linear_velocity, Eigen::Vector3d::Zero());
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(first.pose_variance[i], i < 3 ? 2e-4 : 3e-4);
    EXPECT_DOUBLE_EQ(first.twist_variance[i], 1e5);  // no earlier pose to differentiate
  }
  TrackedFrame t = first;
  Eigen::Vector3d mean_velocity = Eigen::Vector3d::Zero();
  for (int i = 1; i < 6; ++i) {
    const TrackedFrame previous = t;
    t = tracker.track(feed(frames[i]));
    ASSERT_TRUE(t.result.tracked()) << i;
    ASSERT_TRUE(t.has_twist) << i;
    // The base's motion since the last tracked frame in its own frame, over the time between them.
    const Eigen::Isometry3d delta = previous.fixed_T_base.inverse() * t.fixed_T_base;
    const Eigen::AngleAxisd turn(delta.linear());
    const double dt = frames[i].stamp - frames[i - 1].stamp;
    EXPECT_LT((t.linear_velocity - delta.translation() / dt).norm(), 1e-9) << i;
    EXPECT_LT((t.angular_velocity - turn.axis() * turn.angle() / dt).norm(), 1e-9) << i;
    mean_velocity += t.linear_velocity / 5.0;
    for (int k = 0; k < 6; ++k) EXPECT_DOUBLE_EQ(t.twist_variance[k], 2.0 * (k < 3 ? 2e-4 : 3e-4));
  }
  // Optical z is the base's forward, optical x its right (per-frame differences of noisy poses scatter more).
  EXPECT_NEAR(mean_velocity.x(), 0.005 * 30, 0.03);
  EXPECT_NEAR(mean_velocity.y(), -0.015 * 30, 0.03);
  EXPECT_NEAR(mean_velocity.z(), 0.0, 0.03);
  // The twist is the motion since the last tracked frame, divided by the time between them.
  const TrackedFrame before = t;
  const TrackedFrame lost = tracker.track(feed(withoutDepth(frames[6])));
  ASSERT_EQ(lost.result.state, TrackingState::kLost);
  EXPECT_FALSE(lost.has_twist);
  for (int k = 0; k < 6; ++k) {
    EXPECT_DOUBLE_EQ(lost.pose_variance[k], 1e5);
    EXPECT_DOUBLE_EQ(lost.twist_variance[k], 1e5);
  }
  const TrackedFrame recovered = tracker.track(feed(frames[7]));
  ASSERT_EQ(recovered.result.state, TrackingState::kRecovered);
  ASSERT_TRUE(recovered.has_twist);
  const Eigen::Vector3d moved = (before.fixed_T_base.inverse() * recovered.fixed_T_base).translation();
  const Eigen::Vector3d expected = moved / (frames[7].stamp - frames[5].stamp);
  EXPECT_LT((recovered.linear_velocity - expected).norm(), 1e-9);
  for (int k = 0; k < 6; ++k) {
    EXPECT_DOUBLE_EQ(recovered.pose_variance[k], 10.0 * (k < 3 ? 2e-4 : 3e-4));
    EXPECT_DOUBLE_EQ(recovered.twist_variance[k], 2.0 * 10.0 * (k < 3 ? 2e-4 : 3e-4));
  }
}

TEST(Tracker, TheBasesOdometryMovesTheCameraThroughTheMountWhileLost) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(8);
  Feeder feed;
  Tracker tracker;
  tracker.setMount(someMount(), "camera");
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(tracker.track(feed(frames[i])).result.tracked());
  Eigen::Isometry3d odom_a = Eigen::Isometry3d::Identity(), odom_b = Eigen::Isometry3d::Identity();
  odom_a.translation() = Eigen::Vector3d(1.0, 2.0, 0.0);
  odom_b = odom_a * Eigen::Translation3d(0.04, 0.01, 0.0) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ());
  // The first odometry only sets the reference: no prior yet, the lost frame holds the pose.
  const TrackedFrame held = tracker.track(feed(withoutDepth(frames[5])), &odom_a);
  ASSERT_EQ(held.result.state, TrackingState::kLost);
  EXPECT_LT(maxDifference(held.fixed_T_camera, tracker.anchor() * tracker.estimator().pose()), 1e-15);
  const TrackedFrame moved = tracker.track(feed(withoutDepth(frames[6])), &odom_b);
  ASSERT_EQ(moved.result.state, TrackingState::kLost);
  // The base moved by odom_a^-1 odom_b in its own frame.
  EXPECT_LT(maxDifference(moved.fixed_T_base, held.fixed_T_base * odom_a.inverse() * odom_b), 1e-9);
  // A frame without odometry keeps the reference: nothing moves.
  const TrackedFrame still = tracker.track(feed(withoutDepth(frames[7])));
  EXPECT_LT(maxDifference(still.fixed_T_base, moved.fixed_T_base), 1e-15);
}

TEST(Tracker, TheRecordKeepsTheNewestPosesUpToItsCap) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(7);
  Feeder feed;
  Messages messages;
  TrackerParams params;
  params.trajectory_max_poses = 3;
  params.fixed_frame = "map";
  Tracker tracker(VoConfig::defaults(), params, messages.log());
  tracker.setMount(someMount(), "camera_rgb_optical_frame");
  for (const RgbdFrame& f : frames) tracker.track(feed(f));
  ASSERT_EQ(tracker.trajectory().size(), 3u);
  EXPECT_EQ(tracker.trajectoryDropped(), 4u);
  EXPECT_DOUBLE_EQ(tracker.trajectory().front().stamp, frames[4].stamp);
  EXPECT_DOUBLE_EQ(tracker.trajectory().back().stamp, frames[6].stamp);
  EXPECT_EQ(messages.count(Tracker::Severity::kWarning, "trajectory/max_poses 3 reached"), 1);  // once

  const std::string text = tracker.trajectoryText();
  EXPECT_EQ(text.find("# kinect_vo trajectory: camera_rgb_optical_frame in map, segment 0 (the oldest 4 poses "
                      "dropped at trajectory/max_poses): t tx ty tz qx qy qz qw\n"),
            0u)
      << text;
  int lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_EQ(lines, 4);
  EXPECT_EQ(text, formatTumTrajectory(text.substr(2, text.find('\n') - 2), tracker.trajectoryPoses()));

  // A cap below 1 is refused with a message, not taken as "keep nothing".
  TrackerParams none;
  none.trajectory_max_poses = 0;
  Messages refused;
  EXPECT_EQ(Tracker(VoConfig::defaults(), none, refused.log()).params().trajectory_max_poses, 1000000);
  EXPECT_EQ(refused.count(Tracker::Severity::kWarning, "not positive"), 1);
}

TEST(Tracker, ANonFinitePoseIsNeverRecordedNorDifferentiated) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(4);
  Feeder feed;
  Tracker tracker;
  tracker.setMount(someMount(), "camera");
  ASSERT_TRUE(tracker.track(feed(frames[0])).finite);
  Eigen::Isometry3d broken = someMount();
  broken.translation().z() = std::numeric_limits<double>::quiet_NaN();
  tracker.setMount(broken, "camera");  // the segment started clean: its anchor follows the mount
  const TrackedFrame t = tracker.track(feed(frames[1]));
  EXPECT_TRUE(t.result.tracked());
  EXPECT_FALSE(t.finite);
  EXPECT_FALSE(t.has_twist);
  for (double v : t.twist_variance) EXPECT_DOUBLE_EQ(v, TrackerParams().lost_variance);
  EXPECT_EQ(tracker.trajectory().size(), 1u);
  for (const TumPose& p : tracker.trajectory())
    EXPECT_TRUE(p.position.allFinite() && p.orientation.coeffs().allFinite());

  tracker.setMount(someMount(), "camera");
  const TrackedFrame fixed = tracker.track(feed(frames[2]));
  EXPECT_TRUE(fixed.finite);
  EXPECT_TRUE(fixed.has_twist);  // from frame 0, the last finite tracked one
  EXPECT_EQ(tracker.trajectory().size(), 2u);
}

TEST(Tracker, RelocalisesInALoadedMapOrStartsCleanAfterItsFrames) {
  const kinect_vo::testing::SyntheticScene& scene = kinect_vo::testing::sharedScene();
  std::string pattern = ::testing::TempDir() + "tracker_XXXXXX";
  ASSERT_NE(::mkdtemp(&pattern[0]), nullptr);
  const std::string path = pattern + "/map.pcd";

  // A first run maps the scene and saves its landmarks in the fixed frame (as save_landmarks does).
  Feeder feed;
  Tracker mapper;
  mapper.setMount(someMount(), "camera");
  ASSERT_TRUE(mapper.track(feed(scene.render(Eigen::Isometry3d::Identity(), 0.0))).result.tracked());
  SavedLandmarks saved;
  collectLandmarks(mapper.map(), mapper.anchor(), saved);
  ASSERT_GT(saved.size(), 50u);
  ASSERT_EQ(saveLandmarks(path, saved), "");

  TrackerParams params;
  params.landmark_map_file = path;
  params.relocalise_frames = 3;
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(0.05, 0.0, 0.02);
  {
    Messages messages;
    Tracker tracker(VoConfig::defaults(), params, messages.log());
    tracker.setMount(someMount(), "camera");
    const TrackedFrame t = tracker.track(feed(scene.render(moved, 1.0)));
    ASSERT_TRUE(t.result.tracked()) << t.result.reason;
    EXPECT_FALSE(tracker.relocalising());
    EXPECT_EQ(t.segment, 0u);
    // Where the first run would have put that camera: in the fixed frame, not at the mount.
    EXPECT_LT((t.fixed_T_camera.translation() - (someMount() * moved).translation()).norm(), 0.02);
    EXPECT_EQ(messages.count(Tracker::Severity::kInfo, "localised in the loaded landmark map"), 1);
  }
  {
    Messages messages;
    Tracker tracker(VoConfig::defaults(), params, messages.log());
    tracker.setMount(someMount(), "camera");
    EXPECT_EQ(tracker.track(feed(withoutDepth(scene.render(moved, 1.0)))).result.state, TrackingState::kLost);
    EXPECT_TRUE(tracker.relocalising());
    tracker.track(feed(withoutDepth(scene.render(moved, 2.0))));
    const TrackedFrame third = tracker.track(feed(withoutDepth(scene.render(moved, 3.0))));
    EXPECT_TRUE(third.started_over);  // three frames without a match: a clean start without the map
    EXPECT_EQ(third.segment, 1u);
    EXPECT_FALSE(tracker.relocalising());
    EXPECT_EQ(messages.count(Tracker::Severity::kWarning, "no match with the loaded landmark map in 3 frames"), 1);
    const TrackedFrame fresh = tracker.track(feed(scene.render(moved, 4.0)));
    ASSERT_TRUE(fresh.result.tracked());
    EXPECT_LT(maxDifference(fresh.fixed_T_camera, someMount()), 1e-12);
  }
  {
    TrackerParams missing = params;
    missing.landmark_map_file = pattern + "/none.pcd";
    Messages messages;
    Tracker tracker(VoConfig::defaults(), missing, messages.log());
    const TrackedFrame t = tracker.track(feed(scene.render(moved, 1.0)));
    EXPECT_TRUE(t.result.tracked());
    EXPECT_FALSE(tracker.relocalising());
    EXPECT_EQ(messages.count(Tracker::Severity::kError, "cannot load the landmark map"), 1);
  }
  std::remove(path.c_str());
  std::remove(descriptorPathFor(path).c_str());
  ::rmdir(pattern.c_str());
}

TEST(Tracker, PoseThroughTheMessageIsWhatTheMapServerRebuilds) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(2.9, Eigen::Vector3d(0.2, -1, 0.4).normalized())).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(1.0 / 3.0, -7.25, 1e-3);
  const Eigen::Isometry3d out = throughPoseMessage(pose);
  // The translation travels as three float64: bit for bit.
  EXPECT_EQ(out.translation(), pose.translation());
  EXPECT_LT(maxDifference(out, pose), 1e-14);
  // The two conversions in sequence: Quaterniond(R).normalized() on the way out; on the way in the four
  // numbers divided by their norm, then toRotationMatrix (octomap_sink conversions::toIsometry).
  const Eigen::Quaterniond sent = Eigen::Quaterniond(pose.linear()).normalized();
  Eigen::Quaterniond got(sent.w(), sent.x(), sent.y(), sent.z());
  got.coeffs() /= got.norm();
  EXPECT_EQ(out.linear(), got.toRotationMatrix());
}

namespace {

// The back-end on, inline (deterministic), a keyframe every ~3 frames of the slow motion (16 mm a frame).
VoConfig withBackend() {
  VoConfig config = VoConfig::defaults();
  config.backend.enabled = true;
  config.backend.keyframe_distance = 0.04;
  config.backend.vocabulary_file = std::string(KINECT_VO_SOURCE_DIR) + "/config/loop_vocabulary.voc";
  return config;
}

TrackerParams inlineBackend() {
  TrackerParams params;
  params.backend_inline = true;
  return params;
}

}  // namespace

TEST(Tracker, WithoutTheBackendNothingIsCorrected) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(4);
  Feeder feed;
  VoConfig config = VoConfig::defaults();
  config.backend.enabled = false;
  Tracker tracker(config);
  EXPECT_EQ(tracker.backend(), nullptr);
  for (const RgbdFrame& frame : frames) {
    const TrackedFrame t = tracker.track(feed(frame));
    EXPECT_FALSE(t.keyframe);
    EXPECT_EQ(t.keyframe_id, -1);
    EXPECT_TRUE(t.map_T_fixed.isApprox(Eigen::Isometry3d::Identity()));
  }
  tracker.finishBackend();  // nothing to wait for
  EXPECT_EQ(tracker.correctedTrajectoryPoses().size(), tracker.trajectory().size());
  for (std::size_t k = 0; k < tracker.trajectory().size(); ++k)
    EXPECT_EQ(tracker.correctedTrajectoryPoses()[k].position, tracker.trajectory()[k].position);
}

TEST(Tracker, KeyframesGoToTheBackendAndFramesHangFromThem) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(12);
  Feeder feed;
  Tracker tracker(withBackend(), inlineBackend());
  tracker.setMount(someMount(), "camera");
  ASSERT_NE(tracker.backend(), nullptr);
  std::size_t keyframes = 0;
  std::int64_t last_id = -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const TrackedFrame t = tracker.track(feed(frames[i]));
    ASSERT_TRUE(t.result.tracked()) << i << ": " << t.result.reason;
    if (i == 0) EXPECT_TRUE(t.keyframe);  // the first tracked frame starts the graph
    if (t.keyframe) {
      ++keyframes;
      EXPECT_GT(t.keyframe_id, last_id);
    }
    EXPECT_GE(t.keyframe_id, last_id);
    last_id = t.keyframe_id;
    // map -> odom carries the correction; the camera and the base follow it.
    EXPECT_LT(maxDifference(t.map_T_camera, t.map_T_fixed * t.fixed_T_camera), 1e-12);
    EXPECT_LT(maxDifference(t.map_T_base, t.map_T_fixed * t.fixed_T_base), 1e-12);
  }
  EXPECT_GE(keyframes, 3u);
  EXPECT_EQ(tracker.backend()->status().keyframes, keyframes);
  ASSERT_EQ(tracker.trajectoryKeyframes().size(), tracker.trajectory().size());
  // 0.4 s of motion: no loop candidate (loop_min_age_s), so the corrected record is the raw one.
  const std::vector<TumPose> corrected = tracker.correctedTrajectoryPoses();
  ASSERT_EQ(corrected.size(), tracker.trajectory().size());
  for (std::size_t k = 0; k < corrected.size(); ++k) {
    EXPECT_LT((corrected[k].position - tracker.trajectory()[k].position).norm(), 1e-9);
    EXPECT_GT(std::abs(corrected[k].orientation.dot(tracker.trajectory()[k].orientation)), 1 - 1e-12);
  }
  EXPECT_NE(tracker.correctedTrajectoryText().find("in map (corrected"), std::string::npos);
}

TEST(Tracker, ACleanRestartResetsTheBackendAndReconfigureContinuesIt) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(12);
  Feeder feed;
  Tracker tracker(withBackend(), inlineBackend());
  for (int i = 0; i < 6; ++i) tracker.track(feed(frames[i]));
  const std::size_t before = tracker.backend()->status().keyframes;
  ASSERT_GE(before, 2u);
  // A keep-pose restart: the graph goes on.
  VoConfig other = withBackend();
  other.ransac.inlier_threshold *= 1.5;
  tracker.reconfigure(other);
  for (int i = 6; i < 9; ++i) tracker.track(feed(frames[i]));
  EXPECT_GT(tracker.backend()->status().keyframes, before);
  // A clean restart: the graph starts over with the new segment.
  tracker.reset("reset requested");
  EXPECT_EQ(tracker.backend()->status().keyframes, 0u);
  EXPECT_TRUE(tracker.trajectoryKeyframes().empty());
  const TrackedFrame first = tracker.track(feed(frames[9]));
  EXPECT_TRUE(first.keyframe);
  EXPECT_EQ(tracker.backend()->status().keyframes, 1u);
  // Switching it off by reconfiguring ends it.
  VoConfig off = withBackend();
  off.backend.enabled = false;
  tracker.reconfigure(off);
  EXPECT_EQ(tracker.backend(), nullptr);
}

TEST(Tracker, AMovedTrackerKeepsItsBackend) {
  const std::vector<RgbdFrame> frames = kinect_vo::testing::slowMotionFrames(8);
  Feeder feed;
  Messages messages;
  Tracker original(withBackend(), TrackerParams(), messages.log());  // the back-end on its own thread
  for (int i = 0; i < 4; ++i) original.track(feed(frames[i]));
  Tracker moved(std::move(original));
  for (int i = 4; i < 8; ++i) moved.track(feed(frames[i]));
  moved.finishBackend();
  EXPECT_EQ(moved.backend()->status().queued, 0u);
  EXPECT_GE(moved.backend()->status().keyframes, 2u);
  EXPECT_EQ(moved.correctedTrajectoryPoses().size(), moved.trajectory().size());
}
