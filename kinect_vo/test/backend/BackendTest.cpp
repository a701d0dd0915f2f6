// The back-end on synthetic keyframes: a camera driving laps of a circle inside a textured cylinder (a room),
// its odometry drifting, so that loops are there to be found; and a second, identical room far away, where a
// geometrically perfect match is a false loop.
#include <array>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/backend.h"

namespace kinect_vo {
namespace {

const std::string kVocabulary = std::string(KINECT_VO_SOURCE_DIR) + "/config/loop_vocabulary.voc";

CameraModel kinect() {
  CameraModel c;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

// A camera optical frame (z forward, y down) at `position` looking horizontally along `heading` [rad].
Eigen::Isometry3d lookingOut(const Eigen::Vector3d& position, double heading) {
  const Eigen::Vector3d forward(std::cos(heading), std::sin(heading), 0.0), up(0, 0, 1);
  Eigen::Matrix3d r;
  r.col(0) = forward.cross(up);
  r.col(1) = -up;
  r.col(2) = forward;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = r;
  pose.translation() = position;
  return pose;
}

// Landmarks on the wall of a cylinder (radius 4 m, 2.5 m high) around `centre`, each with its own descriptor.
struct Room {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<std::uint8_t, 32>> descriptors;
};

Room makeRoom(const Eigen::Vector3d& centre, unsigned seed) {
  Room room;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI), height(-1.0, 1.5);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 4000; ++i) {
    const double a = angle(rng);
    room.points.push_back(centre + Eigen::Vector3d(4.0 * std::cos(a), 4.0 * std::sin(a), height(rng)));
    std::array<std::uint8_t, 32> d;
    for (auto& b : d) b = static_cast<std::uint8_t>(byte(rng));
    room.descriptors.push_back(d);
  }
  return room;
}

// What the camera at `world_T_camera` sees of `room`: keypoints, descriptors (a few bits flipped) and 3D points
// (with depth noise) in its optical frame.
FeatureSet observe(const Room& room, const Eigen::Isometry3d& world_T_camera, std::mt19937& rng) {
  const CameraModel camera = kinect();
  const Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_int_distribution<int> bit(0, 255);
  FeatureSet out;
  std::vector<std::array<std::uint8_t, 32>> rows;
  for (std::size_t i = 0; i < room.points.size(); ++i) {
    const Eigen::Vector3d p = camera_T_world * room.points[i];
    if (p.z() < 0.5 || p.z() > 5.0) continue;
    const double u = camera.fx * p.x() / p.z() + camera.cx, v = camera.fy * p.y() / p.z() + camera.cy;
    if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
    out.keypoints.emplace_back(
        cv::Point2f(static_cast<float>(u + 0.3 * noise(rng)), static_cast<float>(v + 0.3 * noise(rng))), 31.0f);
    const double z = p.z() + 0.003 * p.z() * p.z() * noise(rng);
    out.points.push_back((p * (z / p.z())).cast<float>());
    std::array<std::uint8_t, 32> d = room.descriptors[i];
    for (int flip = 0; flip < 3; ++flip) {
      const int b = bit(rng);
      d[b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
    }
    rows.push_back(d);
  }
  out.descriptors.create(static_cast<int>(rows.size()), 32, CV_8UC1);
  for (std::size_t r = 0; r < rows.size(); ++r)
    std::copy(rows[r].begin(), rows[r].end(), out.descriptors.ptr(static_cast<int>(r)));
  out.detected = static_cast<int>(out.size());
  return out;
}

// A keyframe sequence: the truth, the drifting odometry (what the VO hands over) and the features.
struct Sequence {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<KeyframeInput> keyframes;
};

// Odometry with a bias: every step turns a little more than it did and moves a little farther.
Eigen::Isometry3d drift(double yaw_deg, double forward_m) {
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  d.translation() = Eigen::Vector3d(0.0, 0.0, forward_m);
  return d;
}

void append(Sequence& s, const Eigen::Isometry3d& truth, const Room* room, std::mt19937& rng,
            const Eigen::Isometry3d& bias) {
  KeyframeInput k;
  k.frame.id = static_cast<std::int64_t>(s.keyframes.size());
  k.frame.stamp = 1.0 * static_cast<double>(s.keyframes.size());  // one keyframe a second
  k.frame.camera = kinect();
  if (room) k.frame.features = observe(*room, truth, rng);
  k.landmark_ids.assign(k.frame.features.size(), -1);
  if (s.truth.empty()) {
    k.frame.world_T_camera = truth;
  } else {
    const Eigen::Isometry3d step = s.truth.back().inverse() * truth;
    k.frame.world_T_camera = s.keyframes.back().frame.world_T_camera * step * bias;
  }
  s.truth.push_back(truth);
  s.keyframes.push_back(std::move(k));
}

// `laps` laps of a 1.5 m circle around `centre`, 24 keyframes a lap, looking out at the wall.
void laps(Sequence& s, const Room& room, const Eigen::Vector3d& centre, int laps, std::mt19937& rng,
          const Eigen::Isometry3d& bias) {
  for (int i = 0; i < 24 * laps; ++i) {
    const double a = 2 * M_PI * i / 24.0;
    append(s, lookingOut(centre + 1.5 * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0), a), &room, rng, bias);
  }
}

Sequence circuit(int lap_count, unsigned seed) {
  Sequence s;
  std::mt19937 rng(seed);
  const Room room = makeRoom(Eigen::Vector3d::Zero(), 11);
  laps(s, room, Eigen::Vector3d::Zero(), lap_count, rng, drift(0.4, 0.01));
  return s;
}

double positionRms(const std::vector<Eigen::Isometry3d>& estimate, const std::vector<Eigen::Isometry3d>& truth) {
  double sum = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i)
    sum += (estimate[i].translation() - truth[i].translation()).squaredNorm();
  return std::sqrt(sum / truth.size());
}

std::vector<Eigen::Isometry3d> rawPoses(const Sequence& s) {
  std::vector<Eigen::Isometry3d> raw;
  for (const KeyframeInput& k : s.keyframes) raw.push_back(k.frame.world_T_camera);
  return raw;
}

BackendParams params() {
  BackendParams p;
  p.enabled = true;
  p.vocabulary_file = kVocabulary;
  return p;
}

void feed(Backend& backend, const Sequence& s) {
  for (const KeyframeInput& k : s.keyframes) backend.addKeyframe(k);
}

TEST(Backend, LoopsOnACircuitReduceTheDrift) {
  const Sequence s = circuit(2, 1);
  Backend backend(params(), /*inline_mode=*/true);
  feed(backend, s);
  const BackendSnapshot snapshot = backend.snapshot();
  ASSERT_EQ(snapshot.ids.size(), s.keyframes.size());
  const BackendStatus status = backend.status();
  EXPECT_GT(status.loops_accepted, 0u);
  EXPECT_GT(status.optimisations, 0u);
  const double raw = positionRms(rawPoses(s), s.truth), corrected = positionRms(snapshot.corrected, s.truth);
  std::cout << "keyframe position RMS: VO " << raw << " m, back-end " << corrected << " m; loops accepted "
            << status.loops_accepted << " of " << status.loops_found << "\n";
  EXPECT_GT(raw, 0.15);  // the drift is there to be corrected
  EXPECT_LT(corrected, 0.5 * raw);
  // The correction of the newest keyframe maps its raw pose onto its corrected one.
  const Eigen::Isometry3d newest = snapshot.correction * snapshot.raw.back();
  EXPECT_TRUE(newest.isApprox(snapshot.corrected.back(), 1e-9));
  EXPECT_TRUE(backend.correctionAt(snapshot.ids.back()).isApprox(snapshot.correction, 1e-9));
  // Every accepted loop edge is in the g2o text, one EDGE line per edge.
  const std::string g2o = backend.poseGraphG2o();
  std::size_t edges = 0;
  for (std::size_t at = g2o.find("EDGE_SE3:QUAT"); at != std::string::npos; at = g2o.find("EDGE_SE3:QUAT", at + 1))
    ++edges;
  EXPECT_EQ(edges, s.keyframes.size() - 1 + snapshot.loops.size());
  // The records say what happened to every candidate.
  std::size_t accepted = 0;
  for (const LoopRecord& r : backend.loops()) {
    EXPECT_TRUE(r.by_appearance || r.by_pose);
    EXPECT_GT(r.query_id, r.candidate_id);
    if (r.outcome == LoopRecord::kAccepted)
      ++accepted;
    else
      EXPECT_FALSE(r.reason.empty());
  }
  EXPECT_EQ(accepted, status.loops_accepted);
}

TEST(Backend, WithoutLoopsTheCorrectedPosesAreTheRawOnes) {
  // One lap of 24 keyframes 1 s apart with loop_min_age_s beyond the run: no candidate, no correction.
  const Sequence s = circuit(1, 2);
  BackendParams p = params();
  p.loop_min_age_s = 1000.0;
  Backend backend(p, true);
  feed(backend, s);
  const BackendSnapshot snapshot = backend.snapshot();
  EXPECT_EQ(backend.status().loops_found, 0u);
  for (std::size_t k = 0; k < snapshot.ids.size(); ++k)
    EXPECT_TRUE(snapshot.corrected[k].isApprox(snapshot.raw[k], 1e-9));
}

TEST(Backend, ALookAlikeRoomFarAwayIsNotALoop) {
  // A lap in room A, 30 m of corridor without features, then a lap in room B, an exact copy of A: B's keyframes
  // match A's perfectly (the same landmarks, the same relative poses), but the odometry says they are far apart.
  Sequence s;
  std::mt19937 rng(3);
  const Eigen::Vector3d a(0, 0, 0), b(30, 0, 0);
  const Room room_a = makeRoom(a, 11), room_b = makeRoom(b, 11);
  const Eigen::Isometry3d bias = drift(0.2, 0.005);
  laps(s, room_a, a, 1, rng, bias);
  for (int i = 1; i < 60; ++i) append(s, lookingOut(a + Eigen::Vector3d(1.5 + 0.5 * i, 0, 0), 0.0), nullptr, rng, bias);
  laps(s, room_b, b, 1, rng, bias);
  // One lap closes only on its neighbours 15 deg (0.39 m) apart: let the baseline pass them.
  BackendParams p = params();
  p.loop_max_baseline = 1.0;
  Backend backend(p, true);
  feed(backend, s);
  const std::int64_t first_in_b = static_cast<std::int64_t>(s.keyframes.size() - 24);
  int inconsistent = 0, within_a_room = 0;
  for (const LoopRecord& r : backend.loops()) {
    const bool b_to_a = r.query_id >= first_in_b && r.candidate_id < 24;
    if (!b_to_a) {
      // A lap's end closing on its start in the same room is a true loop.
      within_a_room += r.outcome == LoopRecord::kAccepted;
      continue;
    }
    EXPECT_NE(r.outcome, LoopRecord::kAccepted) << r.query_id << " -> " << r.candidate_id;
    if (r.outcome == LoopRecord::kRejectedConsistency) ++inconsistent;
  }
  // The verification did accept the look-alikes: the gate is what refused them.
  EXPECT_GT(inconsistent, 0);
  EXPECT_GT(within_a_room, 0);
  // Room B stays where the odometry put it (30 m away), give or take the drift.
  const BackendSnapshot snapshot = backend.snapshot();
  EXPECT_GT((snapshot.corrected.back().translation() - snapshot.corrected.front().translation()).norm(), 25.0);
  EXPECT_LT(positionRms(snapshot.corrected, s.truth), positionRms(rawPoses(s), s.truth) + 0.05);
}

TEST(Backend, InlineRunsAreDeterministic) {
  const Sequence s = circuit(2, 4);
  Backend first(params(), true), second(params(), true);
  feed(first, s);
  feed(second, s);
  const BackendSnapshot a = first.snapshot(), b = second.snapshot();
  ASSERT_EQ(a.ids, b.ids);
  for (std::size_t k = 0; k < a.ids.size(); ++k) EXPECT_EQ(a.corrected[k].matrix(), b.corrected[k].matrix());
  EXPECT_EQ(first.poseGraphG2o(), second.poseGraphG2o());
  EXPECT_EQ(first.status().loops_accepted, second.status().loops_accepted);
}

TEST(Backend, ResetForgetsEverything) {
  const Sequence s = circuit(2, 5);
  Backend backend(params(), true);
  feed(backend, s);
  ASSERT_GT(backend.status().keyframes, 0u);
  const std::uint64_t revision = backend.status().revision;
  EXPECT_FALSE(backend.wantsKeyframe(s.keyframes.back().frame.world_T_camera));
  backend.reset();
  const BackendStatus status = backend.status();
  EXPECT_EQ(status.keyframes, 0u);
  EXPECT_EQ(status.loops_found, 0u);
  EXPECT_GT(status.revision, revision);
  EXPECT_TRUE(backend.snapshot().ids.empty());
  EXPECT_TRUE(backend.loops().empty());
  EXPECT_TRUE(backend.correctionAt(0).isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(backend.wantsKeyframe(s.keyframes.back().frame.world_T_camera));
  // It starts over: the same keyframes again give what a new back-end gives.
  feed(backend, s);
  Backend fresh(params(), true);
  feed(fresh, s);
  EXPECT_EQ(backend.poseGraphG2o(), fresh.poseGraphG2o());
}

TEST(Backend, WorkerModeDrainsAndMatchesInline) {
  const Sequence s = circuit(2, 6);
  Backend worker(params(), /*inline_mode=*/false);
  feed(worker, s);  // never waits for the processing
  worker.finish();
  const BackendStatus status = worker.status();
  EXPECT_EQ(status.queued, 0u);
  EXPECT_EQ(status.keyframes, s.keyframes.size());
  // One worker processes the keyframes in order, as inline does: the same graph.
  Backend inline_backend(params(), true);
  feed(inline_backend, s);
  EXPECT_EQ(worker.poseGraphG2o(), inline_backend.poseGraphG2o());
  EXPECT_GT(status.cpu_ms, 0.0);
}

TEST(Backend, WorkerResetWhileBusyLeavesADefinedState) {
  const Sequence s = circuit(2, 7);
  Backend worker(params(), false);
  feed(worker, s);
  worker.reset();  // drops what is queued; the keyframe being processed publishes nothing
  worker.finish();
  EXPECT_EQ(worker.status().keyframes, 0u);
  EXPECT_TRUE(worker.snapshot().ids.empty());
  feed(worker, s);
  worker.finish();
  EXPECT_EQ(worker.status().keyframes, s.keyframes.size());
}

TEST(Backend, KeyframeRuleFollowsTheLastKeyframe) {
  BackendParams p = params();
  p.keyframe_distance = 0.2;
  p.keyframe_angle_deg = 15.0;
  Backend backend(p, true);
  const Eigen::Isometry3d origin = lookingOut(Eigen::Vector3d::Zero(), 0.0);
  EXPECT_TRUE(backend.wantsKeyframe(origin));
  KeyframeInput k;
  k.frame.world_T_camera = origin;
  k.frame.camera = kinect();
  backend.addKeyframe(k);
  EXPECT_FALSE(backend.wantsKeyframe(origin * Eigen::Translation3d(0, 0, 0.1)));
  EXPECT_TRUE(backend.wantsKeyframe(origin * Eigen::Translation3d(0, 0, 0.25)));
  EXPECT_FALSE(backend.wantsKeyframe(lookingOut(Eigen::Vector3d::Zero(), 10 * M_PI / 180)));
  EXPECT_TRUE(backend.wantsKeyframe(lookingOut(Eigen::Vector3d::Zero(), 20 * M_PI / 180)));
  Eigen::Isometry3d bad = origin;
  bad.translation().x() = std::nan("");
  EXPECT_FALSE(backend.wantsKeyframe(bad));
}

TEST(Backend, AMissingVocabularyLeavesLoopsByPose) {
  BackendParams p = params();
  p.vocabulary_file = "/nonexistent/vocabulary.voc";
  std::vector<std::string> messages;
  Backend backend(p, true, [&](Backend::Severity, const std::string& text) { messages.push_back(text); });
  ASSERT_FALSE(messages.empty());
  const Sequence s = circuit(2, 8);
  feed(backend, s);
  bool any_by_appearance = false;
  for (const LoopRecord& r : backend.loops()) any_by_appearance |= r.by_appearance;
  EXPECT_FALSE(any_by_appearance);
  EXPECT_GT(backend.status().loops_accepted, 0u);
}

}  // namespace
}  // namespace kinect_vo
