#include <octomap_sink/keyframe_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <thread>

using octomap_sink::checkKeyframePoses;
using octomap_sink::KeyframePoses;
using octomap_sink::KeyframeStore;
using octomap_sink::KeyframeStoreParams;
using octomap_sink::MapFollower;
using octomap_sink::OccupancyMap;
using octomap_sink::RecentFrame;
namespace st = octomap_sink::test;

namespace {
// A camera at `camera` sees a 0.6 m x 0.6 m wall 2.05 m ahead of it (along its viewing direction).
st::Cloud wallAhead(const Eigen::Isometry3d& camera) {
  st::Cloud cloud;
  for (double u = -0.295; u <= 0.295; u += 0.01)
    for (double v = -0.295; v <= 0.295; v += 0.01) {
      cloud.push_back(float(u));
      cloud.push_back(float(v));
      cloud.push_back(2.05f);
    }
  (void)camera;  // the cloud is in the camera frame: the same for every pose
  return cloud;
}

Eigen::Isometry3d cameraAt(double y) { return st::opticalPose(Eigen::Vector3d(0.0, y, 0.0)); }

Eigen::Isometry3d shift(double dx, double dy, double dz) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(dx, dy, dz);
  return t;
}

bool occupiedAt(const OccupancyMap& map, double x, double y, double z) {
  const octomap::OcTreeNode* node = map.tree().search(x, y, z);
  return node != nullptr && map.tree().isNodeOccupied(node);
}

KeyframePoses graphOf(std::uint64_t revision, const std::vector<std::int64_t>& ids, const std::vector<double>& stamps,
                      const std::vector<Eigen::Isometry3d>& poses,
                      const Eigen::Isometry3d& correction = Eigen::Isometry3d::Identity()) {
  KeyframePoses graph;
  graph.revision = revision;
  graph.ids = ids;
  graph.stamps = stamps;
  graph.poses = poses;
  graph.map_T_fixed = correction;
  return graph;
}

// What the map server's worker does with one frame: filter, then under the map's write lock insert at the
// latest correction and hand the kept cloud to the follower.
void insertLive(OccupancyMap& map, std::shared_mutex& mutex, MapFollower& follower, double stamp,
                const Eigen::Isometry3d& fixed_T_camera) {
  const st::Cloud cloud = wallAhead(fixed_T_camera);
  std::vector<float> kept = follower.filter(cloud.data(), st::pointCount(cloud), 3);
  std::unique_lock<std::shared_mutex> write(mutex);
  map.insertCloud(cloud.data(), st::pointCount(cloud), 3, follower.correction() * fixed_T_camera);
  follower.frameInserted(stamp, fixed_T_camera, std::move(kept));
}
}  // namespace

TEST(KeyframePoses, CheckRefusesMalformedGraphs) {
  const Eigen::Isometry3d pose = cameraAt(0.0);
  EXPECT_EQ(checkKeyframePoses(graphOf(1, {1, 2}, {0.1, 0.2}, {pose, pose})), "");
  EXPECT_EQ(checkKeyframePoses(KeyframePoses()), "");
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 2}, {0.1}, {pose, pose})).find("lengths disagree"), std::string::npos);
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 2}, {0.1, 0.2}, {pose})).find("lengths disagree"), std::string::npos);
  EXPECT_NE(checkKeyframePoses(graphOf(1, {2, 1}, {0.1, 0.2}, {pose, pose})).find("ascending"), std::string::npos);
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 1}, {0.1, 0.2}, {pose, pose})).find("ascending"), std::string::npos);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 2}, {0.1, nan}, {pose, pose})).find("stamp"), std::string::npos);
  Eigen::Isometry3d bad = pose;
  bad.translation().x() = nan;
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 2}, {0.1, 0.2}, {pose, bad})).find("non-finite"), std::string::npos);
  bad = pose;
  bad.linear() *= 2.0;
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1, 2}, {0.1, 0.2}, {bad, pose})).find("rotation"), std::string::npos);
  EXPECT_NE(checkKeyframePoses(graphOf(1, {1}, {0.1}, {pose}, bad)).find("correction"), std::string::npos);

  const KeyframePoses graph = graphOf(1, {3, 7, 9}, {0.1, 0.2, 0.3}, {cameraAt(3), cameraAt(7), cameraAt(9)});
  Eigen::Isometry3d found;
  ASSERT_TRUE(graph.poseOf(7, found));
  EXPECT_DOUBLE_EQ(found.translation().y(), 7.0);
  EXPECT_FALSE(graph.poseOf(8, found));
  EXPECT_FALSE(graph.poseOf(10, found));
}

TEST(KeyframeStore, KeyframeNamedAfterItsFrameFindsItsCloudInTheRing) {
  KeyframeStore store;
  const st::Cloud cloud = wallAhead(cameraAt(0));
  for (int i = 0; i < 10; ++i)
    store.addFrame(100.0 + 0.1 * i, cameraAt(0), store.filter(cloud.data(), st::pointCount(cloud), 3));
  const KeyframeStore::GraphChange change = store.setGraph(graphOf(0, {4}, {100.4 + 1e-7}, {cameraAt(0)}));
  EXPECT_EQ(change.keyframes_added, 1u);
  EXPECT_EQ(change.keyframes_waiting, 0u);
  EXPECT_FALSE(change.moved) << "the first graph is the baseline";
  ASSERT_TRUE(store.keyframes().has(4));
  EXPECT_DOUBLE_EQ(store.keyframes().stampOf(4), 100.4 + 1e-7);
  EXPECT_GT(store.keyframes().bytes(), 0u);
  // Named again (the same graph, or one with more keyframes): kept once.
  EXPECT_EQ(store.setGraph(graphOf(0, {4}, {100.4}, {cameraAt(0)})).keyframes_added, 0u);
  EXPECT_TRUE(store.setGraph(graphOf(1, {4}, {100.4}, {cameraAt(1)})).moved);
}

TEST(KeyframeStore, KeyframeNamedBeforeItsCloudWaitsForIt) {
  KeyframeStoreParams params;
  params.ring_seconds = 1.0;
  KeyframeStore store(params);
  const st::Cloud cloud = wallAhead(cameraAt(0));
  store.addFrame(10.0, cameraAt(0), store.filter(cloud.data(), st::pointCount(cloud), 3));
  const KeyframeStore::GraphChange change =
      store.setGraph(graphOf(0, {1, 2}, {10.5, 11.0}, {cameraAt(0), cameraAt(0)}));
  EXPECT_EQ(change.keyframes_waiting, 2u);
  EXPECT_EQ(store.keyframesWaiting(), 2u);
  store.addFrame(10.5, cameraAt(0), store.filter(cloud.data(), st::pointCount(cloud), 3));
  EXPECT_TRUE(store.keyframes().has(1));
  EXPECT_FALSE(store.keyframes().has(2));
  // Keyframe 2's frame never comes: once the frames are more than ring_seconds past it, it is given up.
  store.addFrame(11.9, cameraAt(0), {});
  EXPECT_EQ(store.keyframesWaiting(), 1u);
  store.addFrame(12.1, cameraAt(0), {});
  EXPECT_EQ(store.keyframesWaiting(), 0u);
  EXPECT_EQ(store.keyframesMissed(), 1u);
  EXPECT_FALSE(store.keyframes().has(2));
  // A keyframe older than anything in the ring is missed at once.
  store.setGraph(graphOf(0, {1, 2, 3}, {10.5, 11.0, 1.0}, {cameraAt(0), cameraAt(0), cameraAt(0)}));
  EXPECT_EQ(store.keyframesMissed(), 2u);
}

TEST(KeyframeStore, RingKeepsRingSecondsUnlessHeld) {
  KeyframeStoreParams params;
  params.ring_seconds = 0.5;
  params.max_recent_frames = 20;
  KeyframeStore store(params);
  for (int i = 0; i < 30; ++i) store.addFrame(0.1 * i, cameraAt(0), {0.f, 0.f, 1.f});
  EXPECT_EQ(store.recentFrames(), 6u);  // 2.4 .. 2.9 s
  EXPECT_EQ(store.recentBytes(), 6 * 3 * sizeof(float));

  // A rebuild holds the frames after its snapshot: they outlive ring_seconds ...
  store.hold(store.lastSequence());
  for (int i = 30; i < 40; ++i) store.addFrame(0.1 * i, cameraAt(0), {0.f, 0.f, 1.f});
  std::vector<RecentFrame> after = store.framesAfter(30);
  ASSERT_EQ(after.size(), 10u);
  EXPECT_EQ(after.front().sequence, 31u);
  EXPECT_EQ(after.back().sequence, 40u);
  EXPECT_EQ(store.heldFramesLost(), 0u);
  // ... up to max_recent_frames; beyond it the oldest go and are counted.
  for (int i = 40; i < 55; ++i) store.addFrame(0.1 * i, cameraAt(0), {0.f, 0.f, 1.f});
  EXPECT_EQ(store.recentFrames(), 20u);
  EXPECT_EQ(store.heldFramesLost(), 5u);
  EXPECT_EQ(store.framesAfter(30).front().sequence, 36u);
  store.release();
  store.addFrame(5.5, cameraAt(0), {0.f, 0.f, 1.f});
  EXPECT_EQ(store.recentFrames(), 6u);
  EXPECT_TRUE(store.framesAfter(store.lastSequence()).empty());
}

TEST(KeyframeStore, KeyframesTheGraphNoLongerNamesAreForgotten) {
  KeyframeStore store;
  for (int i = 0; i < 3; ++i) store.addFrame(i, cameraAt(0), {0.f, 0.f, 1.f});
  store.setGraph(graphOf(0, {0, 1, 2}, {0, 1, 2}, {cameraAt(0), cameraAt(0), cameraAt(0)}));
  EXPECT_EQ(store.keyframes().size(), 3u);
  const KeyframeStore::GraphChange change = store.setGraph(graphOf(1, {0, 2}, {0, 2}, {cameraAt(0), cameraAt(0)}));
  EXPECT_EQ(change.keyframes_dropped, 1u);
  EXPECT_FALSE(store.keyframes().has(1));
  store.clear();
  EXPECT_FALSE(store.hasGraph());
  EXPECT_EQ(store.keyframes().size(), 0u);
  EXPECT_EQ(store.recentFrames(), 0u);
}

TEST(KeyframeStore, RejectsBadParameters) {
  for (auto bad : {+[](KeyframeStoreParams& p) { p.voxel = 0.0; }, +[](KeyframeStoreParams& p) { p.max_points = 0; },
                   +[](KeyframeStoreParams& p) { p.ring_seconds = -1.0; },
                   +[](KeyframeStoreParams& p) { p.voxel = std::numeric_limits<double>::quiet_NaN(); }}) {
    KeyframeStoreParams params;
    bad(params);
    EXPECT_NE(params.validate(), "");
    EXPECT_THROW(KeyframeStore store(params), std::invalid_argument);
  }
}

TEST(ReinsertFrames, PutsFramesAtTheCorrectedPose) {
  KeyframeStore store;
  const st::Cloud cloud = wallAhead(cameraAt(0));
  store.addFrame(1.0, cameraAt(0.0), store.filter(cloud.data(), st::pointCount(cloud), 3));
  store.addFrame(2.0, cameraAt(3.0), store.filter(cloud.data(), st::pointCount(cloud), 3));
  OccupancyMap map;
  const std::uint64_t last = octomap_sink::reinsertFrames(store.framesAfter(0), shift(0.0, 0.0, 1.0), map, 0);
  EXPECT_EQ(last, 2u);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 1.05));
  EXPECT_TRUE(occupiedAt(map, 2.05, 3.05, 1.05));
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, 0.05));
  EXPECT_EQ(octomap_sink::reinsertFrames({}, shift(0, 0, 0), map, 7), 7u);
}

TEST(LowerThisThreadPriority, TakesEffectOnTheCallingThreadOnly) {
  const id_t main_tid = id_t(::syscall(SYS_gettid));
  errno = 0;
  const int main_nice = ::getpriority(PRIO_PROCESS, main_tid);
  std::string problem;
  int got = 0;
  std::thread lowered([&] {
    problem = octomap_sink::lowerThisThreadPriority(19);
    got = ::getpriority(PRIO_PROCESS, id_t(::syscall(SYS_gettid)));
  });
  lowered.join();
  EXPECT_EQ(problem, "");
  EXPECT_EQ(got, 19);
  EXPECT_EQ(::getpriority(PRIO_PROCESS, main_tid), main_nice);
}

TEST(MapFollower, NewRevisionRebuildsTheMapAtTheCorrectedPoses) {
  OccupancyMap map;
  std::shared_mutex mutex;
  int swaps = 0;
  MapFollower follower(map, mutex, KeyframeStoreParams(), true, [&swaps] { ++swaps; });

  // Five keyframes 1 m apart along y, each seeing its own wall; then the back-end says all of them were 0.5 m
  // higher and 2 m further along y than the VO thought.
  std::vector<std::int64_t> ids;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> raw, corrected;
  for (int i = 0; i < 5; ++i) {
    insertLive(map, mutex, follower, 10.0 + 0.1 * i, cameraAt(i));
    ids.push_back(i);
    stamps.push_back(10.0 + 0.1 * i);
    raw.push_back(cameraAt(i));
    corrected.push_back(shift(0.0, 2.0, 0.5) * cameraAt(i));
  }
  follower.setGraph(graphOf(0, ids, stamps, raw));
  EXPECT_TRUE(follower.waitIdle(std::chrono::seconds(5)));
  EXPECT_EQ(follower.status().rebuilds_started, 0u) << "revision 0 of the first graph moves nothing";
  EXPECT_EQ(follower.status().keyframes, 5u);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 0.05));

  follower.setGraph(graphOf(1, ids, stamps, corrected, shift(0.0, 2.0, 0.5)));
  ASSERT_TRUE(follower.waitIdle(std::chrono::seconds(30)));
  const MapFollower::Status status = follower.status();
  EXPECT_EQ(status.rebuilds_done, 1u);
  EXPECT_EQ(status.map_revision, 1u);
  EXPECT_EQ(status.priority, "nice 19");
  EXPECT_GT(status.last_rebuild_ms, 0.0);
  EXPECT_EQ(status.last_rebuild_keyframes, 5u);
  EXPECT_EQ(swaps, 1);
  std::shared_lock<std::shared_mutex> read(mutex);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(occupiedAt(map, 2.05, i + 2.05, 0.55)) << i;
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, 0.05)) << "the wall at the old pose is gone";
  EXPECT_FALSE(occupiedAt(map, 2.05, 1.05, 0.05));

  // rebuildNow gives the same map, and gives it again bit for bit.
  OccupancyMap a, b;
  ASSERT_TRUE(follower.rebuildNow(a));
  ASSERT_TRUE(follower.rebuildNow(b));
  EXPECT_EQ(a.toFullBytes(), b.toFullBytes());
  EXPECT_EQ(a.toFullBytes(), map.toFullBytes());
}

TEST(MapFollower, FramesInsertedWhileRebuildingAreNotLost) {
  OccupancyMap map;
  std::shared_mutex mutex;
  MapFollower follower(map, mutex, KeyframeStoreParams(), true);
  // Enough keyframes that the rebuild takes a while (all in one place), then live frames while it runs, each
  // seeing a wall at its own height. Whether a frame comes before the snapshot, during the rebuild or after the
  // swap depends on the machine; in every case it must end up in the map at the corrected pose.
  std::vector<std::int64_t> ids;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 150; ++i) {
    insertLive(map, mutex, follower, 0.01 * i, cameraAt(0));
    ids.push_back(i);
    stamps.push_back(0.01 * i);
    poses.push_back(cameraAt(0));
  }
  follower.setGraph(graphOf(0, ids, stamps, poses));
  const Eigen::Isometry3d correction = shift(0.0, 0.0, 3.0);
  for (Eigen::Isometry3d& pose : poses) pose = correction * pose;
  follower.setGraph(graphOf(1, ids, stamps, poses, correction));
  for (int j = 0; j < 12; ++j) insertLive(map, mutex, follower, 2.0 + 0.01 * j, cameraAt(3.0 + 1.0 * j));
  ASSERT_TRUE(follower.waitIdle(std::chrono::seconds(60)));

  const MapFollower::Status status = follower.status();
  EXPECT_EQ(status.rebuilds_done, 1u);
  EXPECT_EQ(status.held_frames_lost, 0u);
  std::shared_lock<std::shared_mutex> read(mutex);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 3.05)) << "the keyframes' wall at the corrected pose";
  EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, 0.05));
  for (int j = 0; j < 12; ++j) EXPECT_TRUE(occupiedAt(map, 2.05, 3.0 + j + 0.05, 3.05)) << "live frame " << j;
  std::printf("frames re-inserted into the rebuilt map: %llu of 12\n",
              static_cast<unsigned long long>(status.frames_reinserted));
}

TEST(MapFollower, NewerRevisionCancelsOrFollowsAndTheNewestWins) {
  OccupancyMap map;
  std::shared_mutex mutex;
  MapFollower follower(map, mutex, KeyframeStoreParams(), true);
  std::vector<std::int64_t> ids;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 100; ++i) {
    insertLive(map, mutex, follower, 0.01 * i, cameraAt(0));
    ids.push_back(i);
    stamps.push_back(0.01 * i);
    poses.push_back(cameraAt(0));
  }
  follower.setGraph(graphOf(0, ids, stamps, poses));
  for (int revision = 1; revision <= 4; ++revision) {
    std::vector<Eigen::Isometry3d> moved;
    for (const Eigen::Isometry3d& pose : poses) moved.push_back(shift(0.0, 0.0, revision) * pose);
    follower.setGraph(graphOf(revision, ids, stamps, moved, shift(0.0, 0.0, revision)));
  }
  ASSERT_TRUE(follower.waitIdle(std::chrono::seconds(60)));
  const MapFollower::Status status = follower.status();
  EXPECT_EQ(status.map_revision, 4u) << "the newest revision is the one in the map";
  EXPECT_EQ(status.rebuilds_started, status.rebuilds_done + status.rebuilds_cancelled);
  EXPECT_GE(status.rebuilds_done, 1u);
  EXPECT_LE(status.rebuilds_started, 4u) << "requests that came while one ran were merged";
  std::shared_lock<std::shared_mutex> read(mutex);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 4.05));
  for (int z = 0; z < 4; ++z) EXPECT_FALSE(occupiedAt(map, 2.05, 0.05, z + 0.05)) << z;
}

TEST(MapFollower, ClearForgetsAndWithoutBackgroundNothingIsRebuilt) {
  OccupancyMap map;
  std::shared_mutex mutex;
  MapFollower follower(map, mutex, KeyframeStoreParams(), false);
  OccupancyMap out;
  EXPECT_FALSE(follower.rebuildNow(out)) << "no graph yet";
  insertLive(map, mutex, follower, 1.0, cameraAt(0));
  follower.setGraph(graphOf(0, {1}, {1.0}, {cameraAt(0)}));
  follower.setGraph(graphOf(1, {1}, {1.0}, {cameraAt(5)}));
  EXPECT_TRUE(follower.waitIdle(std::chrono::seconds(1)));
  EXPECT_EQ(follower.status().rebuilds_started, 0u);
  EXPECT_TRUE(occupiedAt(map, 2.05, 0.05, 0.05)) << "rebuild/enabled off: the live map stays as it was";
  // save_map's path still rebuilds at the latest poses.
  ASSERT_TRUE(follower.rebuildNow(out));
  EXPECT_TRUE(occupiedAt(out, 2.05, 5.05, 0.05));
  EXPECT_FALSE(occupiedAt(out, 2.05, 0.05, 0.05));
  follower.clear();
  EXPECT_FALSE(follower.hasGraph());
  EXPECT_EQ(follower.status().keyframes, 0u);
  EXPECT_FALSE(follower.rebuildNow(out));
}
