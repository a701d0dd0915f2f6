#include <octomap_sink/keyframe_map.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace octomap_sink {
namespace {
constexpr int kRebuildNice = 19;
// Live frames left for the final step of a swap, under the map's write lock. The catch-up before it re-inserts
// the rest without the lock: one kept cloud costs ~1-2 ms to insert, so the worker waits for at most a few of
// them (it has a queue of 3 frames, kMaxPendingFrames in the nodelet).
constexpr std::size_t kFramesUnderLock = 2;
// Catch-up rounds before the rest is done under the lock anyway (frames arriving faster than they are
// re-inserted must not keep a rebuild from ever being swapped in).
constexpr int kMaxCatchUpRounds = 8;
// A running rebuild is cancelled by a newer revision at most this many times in a row; then it is let finish, so a
// back-end that moves its poses more often than a rebuild takes still gets a map that follows.
constexpr int kMaxConsecutiveCancels = 3;

std::string checkPose(const Eigen::Isometry3d& pose) {
  if (!pose.matrix().allFinite()) return "a non-finite value";
  const Eigen::Matrix3d r = pose.linear();
  if (!(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-3) || std::abs(r.determinant() - 1.0) > 1e-3)
    return "a linear part that is not a rotation";
  return {};
}
}  // namespace

bool KeyframePoses::poseOf(std::int64_t id, Eigen::Isometry3d& map_T_camera) const {
  const auto found = std::lower_bound(ids.begin(), ids.end(), id);
  if (found == ids.end() || *found != id) return false;
  const std::size_t i = std::size_t(found - ids.begin());
  if (i >= poses.size()) return false;
  map_T_camera = poses[i];
  return true;
}

std::string checkKeyframePoses(const KeyframePoses& graph) {
  std::ostringstream why;
  if (graph.stamps.size() != graph.ids.size() || graph.poses.size() != graph.ids.size()) {
    why << "array lengths disagree: " << graph.ids.size() << " ids, " << graph.stamps.size() << " stamps, "
        << graph.poses.size() << " poses";
    return why.str();
  }
  for (std::size_t i = 0; i < graph.ids.size(); ++i) {
    if (i > 0 && !(graph.ids[i] > graph.ids[i - 1])) {
      why << "ids are not strictly ascending (" << graph.ids[i - 1] << " then " << graph.ids[i] << ")";
      return why.str();
    }
    if (!std::isfinite(graph.stamps[i])) {
      why << "keyframe " << graph.ids[i] << " has a non-finite stamp";
      return why.str();
    }
    const std::string bad = checkPose(graph.poses[i]);
    if (!bad.empty()) {
      why << "keyframe " << graph.ids[i] << "'s pose has " << bad;
      return why.str();
    }
  }
  const std::string bad = checkPose(graph.map_T_fixed);
  if (!bad.empty()) return "the correction has " + bad;
  return {};
}

std::string KeyframeStoreParams::validate() const {
  std::ostringstream why;
  if (!(std::isfinite(voxel) && voxel >= 0.001))
    why << "keyframes/voxel must be >= 0.001 m, got " << voxel;
  else if (max_points < 1)
    why << "keyframes/max_points must be >= 1";
  else if (!(std::isfinite(ring_seconds) && ring_seconds > 0.0))
    why << "keyframes/ring_seconds must be > 0 s, got " << ring_seconds;
  else if (max_recent_frames < 1)
    why << "max_recent_frames must be >= 1";
  else if (!(std::isfinite(stamp_tolerance) && stamp_tolerance >= 0.0))
    why << "stamp_tolerance must be >= 0 s, got " << stamp_tolerance;
  return why.str();
}

// ---- KeyframeStore --------------------------------------------------------------------------------------------

KeyframeStore::KeyframeStore(const KeyframeStoreParams& params) : params_(params) {
  const std::string why = params_.validate();
  if (!why.empty()) throw std::invalid_argument("octomap_sink::KeyframeStoreParams: " + why);
}

std::vector<float> KeyframeStore::filter(const float* xyz, std::size_t count, std::size_t stride_floats) const {
  return voxelFilterCloud(xyz, count, stride_floats, params_.voxel, params_.max_points);
}

std::uint64_t KeyframeStore::addFrame(double stamp, const Eigen::Isometry3d& fixed_T_camera,
                                      std::vector<float> voxel_xyz) {
  RecentFrame frame;
  frame.sequence = ++sequence_;
  frame.stamp = stamp;
  frame.fixed_T_camera = fixed_T_camera;
  voxel_xyz.resize(voxel_xyz.size() / 3 * 3);
  frame.xyz = std::make_shared<const std::vector<float>>(std::move(voxel_xyz));

  // A keyframe named before its frame went into the map gets the frame's cloud now; one whose frame should have
  // come long ago never will (the frame was dropped or refused).
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    if (std::abs(it->second - stamp) <= params_.stamp_tolerance) {
      keyframes_.add(it->first, it->second, frame.xyz);
      it = waiting_.erase(it);
    } else if (stamp - it->second > params_.ring_seconds) {
      ++missed_;
      missed_ids_.insert(it->first);
      it = waiting_.erase(it);
    } else {
      ++it;
    }
  }
  ring_.push_back(std::move(frame));
  trim(stamp);
  return sequence_;
}

void KeyframeStore::trim(double newest_stamp) {
  while (!ring_.empty()) {
    const RecentFrame& oldest = ring_.front();
    const bool held = held_after_ != kNotHeld && oldest.sequence > held_after_;
    if (ring_.size() > params_.max_recent_frames) {
      if (held) ++held_lost_;
    } else if (held || std::abs(newest_stamp - oldest.stamp) <= params_.ring_seconds) {
      // Held frames and everything after them stay; so do frames within the ring's time span (a stamp that
      // jumped back, a bag played again, also ages the ring).
      break;
    }
    ring_.pop_front();
  }
}

const RecentFrame* KeyframeStore::findRecent(double stamp) const {
  const RecentFrame* best = nullptr;
  double best_gap = params_.stamp_tolerance;
  for (auto it = ring_.rbegin(); it != ring_.rend(); ++it) {
    const double gap = std::abs(it->stamp - stamp);
    if (gap <= best_gap) {
      best = &*it;
      best_gap = gap;
    }
  }
  return best;
}

KeyframeStore::GraphChange KeyframeStore::setGraph(KeyframePoses graph) {
  GraphChange change;
  change.moved = have_graph_ && graph.revision != graph_.revision;

  // Forget keyframes the back-end no longer keeps (their clouds would never be inserted again).
  for (const std::int64_t id : keyframes_.ids())
    if (!std::binary_search(graph.ids.begin(), graph.ids.end(), id)) {
      keyframes_.remove(id);
      ++change.keyframes_dropped;
    }
  for (auto it = waiting_.begin(); it != waiting_.end();)
    it = std::binary_search(graph.ids.begin(), graph.ids.end(), it->first) ? std::next(it) : waiting_.erase(it);
  for (auto it = missed_ids_.begin(); it != missed_ids_.end();)
    it = std::binary_search(graph.ids.begin(), graph.ids.end(), *it) ? std::next(it) : missed_ids_.erase(it);

  for (std::size_t i = 0; i < graph.ids.size(); ++i) {
    const std::int64_t id = graph.ids[i];
    if (keyframes_.has(id) || waiting_.count(id) != 0 || missed_ids_.count(id) != 0) continue;
    if (const RecentFrame* frame = findRecent(graph.stamps[i])) {
      keyframes_.add(id, graph.stamps[i], frame->xyz);
      ++change.keyframes_added;
    } else if (!ring_.empty() && ring_.back().stamp - graph.stamps[i] > params_.ring_seconds) {
      ++missed_;  // older than anything the ring still holds: its cloud is gone
      missed_ids_.insert(id);
    } else {
      waiting_[id] = graph.stamps[i];
    }
  }
  change.keyframes_waiting = waiting_.size();
  graph_ = std::move(graph);
  have_graph_ = true;
  return change;
}

KeyframeStore::Snapshot KeyframeStore::snapshot() const {
  Snapshot snapshot;
  snapshot.clouds = keyframes_;
  snapshot.graph = graph_;
  snapshot.after_sequence = sequence_;
  return snapshot;
}

std::vector<RecentFrame> KeyframeStore::framesAfter(std::uint64_t sequence) const {
  std::vector<RecentFrame> frames;
  // The ring is in sequence order: find the first one after `sequence` from the back.
  auto first = ring_.end();
  while (first != ring_.begin() && std::prev(first)->sequence > sequence) --first;
  frames.assign(first, ring_.end());
  return frames;
}

void KeyframeStore::hold(std::uint64_t sequence) { held_after_ = sequence; }

std::size_t KeyframeStore::recentBytes() const {
  std::size_t total = 0;
  for (const RecentFrame& frame : ring_) total += frame.xyz->capacity() * sizeof(float);
  return total;
}

void KeyframeStore::clear() {
  ring_.clear();
  waiting_.clear();
  missed_ids_.clear();
  keyframes_.clear();
  graph_ = KeyframePoses();
  have_graph_ = false;
  held_after_ = kNotHeld;
}

// ---- free functions ---------------------------------------------------------------------------------------------

bool rebuildFromSnapshot(const KeyframeStore::Snapshot& snapshot, OccupancyMap& out, const std::atomic<bool>* cancel,
                         RebuildStats* stats) {
  const KeyframePoses& graph = snapshot.graph;
  return snapshot.clouds.rebuild(
      out, [&graph](std::int64_t id, Eigen::Isometry3d& pose) { return graph.poseOf(id, pose); }, cancel, stats);
}

std::uint64_t reinsertFrames(const std::vector<RecentFrame>& frames, const Eigen::Isometry3d& map_T_fixed,
                             OccupancyMap& map, std::uint64_t after) {
  std::uint64_t last = after;
  for (const RecentFrame& frame : frames) {
    const Eigen::Isometry3d map_T_camera = map_T_fixed * frame.fixed_T_camera;
    if (map.checkSensorPose(map_T_camera).empty())
      map.insertCloud(frame.xyz->data(), frame.xyz->size() / 3, 3, map_T_camera);
    last = frame.sequence;
  }
  return last;
}

std::string lowerThisThreadPriority(int nice) {
  // Linux keeps a nice value per thread: PRIO_PROCESS with a thread id changes that thread alone.
  const id_t tid = id_t(::syscall(SYS_gettid));
  if (::setpriority(PRIO_PROCESS, tid, nice) != 0)
    return std::string("setpriority(") + std::to_string(nice) + ") failed: " + std::strerror(errno);
  errno = 0;
  const int got = ::getpriority(PRIO_PROCESS, tid);
  if (errno != 0) return std::string("getpriority failed: ") + std::strerror(errno);
  if (got != nice) return "asked for nice " + std::to_string(nice) + ", the thread has " + std::to_string(got);
  return {};
}

// ---- MapFollower ------------------------------------------------------------------------------------------------

MapFollower::MapFollower(OccupancyMap& map, std::shared_mutex& map_mutex, const KeyframeStoreParams& params,
                         bool background, std::function<void()> on_swapped)
    : map_(map), map_mutex_(map_mutex), on_swapped_(std::move(on_swapped)), background_(background), store_(params) {
  status_.priority = background_ ? "starting" : "no rebuild thread (rebuild/enabled false)";
  if (background_) thread_ = std::thread(&MapFollower::rebuildLoop, this);
}

MapFollower::~MapFollower() {
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    stopping_ = true;
    cancel_ = true;
  }
  job_wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::vector<float> MapFollower::filter(const float* xyz, std::size_t count, std::size_t stride_floats) const {
  return store_.filter(xyz, count, stride_floats);  // params_ never change: no lock needed
}

void MapFollower::frameInserted(double stamp, const Eigen::Isometry3d& fixed_T_camera, std::vector<float> voxel_xyz) {
  std::lock_guard<std::mutex> lock(store_mutex_);
  store_.addFrame(stamp, fixed_T_camera, std::move(voxel_xyz));
}

KeyframeStore::GraphChange MapFollower::setGraph(KeyframePoses graph) {
  KeyframeStore::GraphChange change;
  {
    std::lock_guard<std::mutex> lock(store_mutex_);
    change = store_.setGraph(std::move(graph));
  }
  if (change.moved && background_) {
    std::lock_guard<std::mutex> lock(job_mutex_);
    job_requested_ = true;
    if (job_running_ && consecutive_cancels_ < kMaxConsecutiveCancels) {
      cancel_ = true;
      ++consecutive_cancels_;
    }
    job_wake_.notify_all();
  }
  return change;
}

bool MapFollower::hasGraph() const {
  std::lock_guard<std::mutex> lock(store_mutex_);
  return store_.hasGraph();
}

Eigen::Isometry3d MapFollower::correction() const {
  std::lock_guard<std::mutex> lock(store_mutex_);
  return store_.correction();
}

Eigen::Isometry3d MapFollower::toMap(const Eigen::Isometry3d& fixed_T_camera) const {
  std::lock_guard<std::mutex> lock(store_mutex_);
  return store_.hasGraph() ? store_.correction() * fixed_T_camera : fixed_T_camera;
}

bool MapFollower::rebuildNow(OccupancyMap& out, RebuildStats* stats, std::uint64_t* revision) const {
  KeyframeStore::Snapshot snapshot;
  {
    std::lock_guard<std::mutex> lock(store_mutex_);
    if (!store_.hasGraph()) {
      out.reset();
      return false;
    }
    snapshot = store_.snapshot();
  }
  if (revision != nullptr) *revision = snapshot.graph.revision;
  return rebuildFromSnapshot(snapshot, out, nullptr, stats);
}

void MapFollower::clear() {
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    job_requested_ = false;
    if (job_running_) cancel_ = true;
  }
  std::lock_guard<std::mutex> lock(store_mutex_);
  store_.clear();
}

bool MapFollower::waitIdle(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(job_mutex_);
  return job_wake_.wait_for(lock, timeout, [this] { return !job_requested_ && !job_running_; });
}

MapFollower::Status MapFollower::status() const {
  Status status;
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    status = status_;
  }
  std::lock_guard<std::mutex> lock(store_mutex_);
  status.keyframes = store_.keyframes().size();
  status.keyframe_bytes = store_.keyframes().bytes();
  status.recent_frames = store_.recentFrames();
  status.recent_bytes = store_.recentBytes();
  status.keyframes_waiting = store_.keyframesWaiting();
  status.keyframes_missed = store_.keyframesMissed();
  status.held_frames_lost = store_.heldFramesLost();
  status.have_graph = store_.hasGraph();
  status.graph_revision = store_.graph().revision;
  return status;
}

void MapFollower::rebuildLoop() {
  const std::string problem = lowerThisThreadPriority(kRebuildNice);
  {
    std::lock_guard<std::mutex> lock(job_mutex_);
    status_.priority = problem.empty() ? "nice " + std::to_string(kRebuildNice) : problem;
  }
  std::unique_lock<std::mutex> lock(job_mutex_);
  while (true) {
    job_wake_.wait(lock, [this] { return stopping_ || job_requested_; });
    if (stopping_) break;
    job_requested_ = false;
    job_running_ = true;
    cancel_ = false;
    ++status_.rebuilds_started;
    lock.unlock();

    bool done = false;
    std::string failure;
    try {
      done = rebuildOnce();
    } catch (const std::exception& e) {
      failure = e.what();
    } catch (...) {
      failure = "unknown exception";
    }
    {
      std::lock_guard<std::mutex> store_lock(store_mutex_);
      store_.release();
    }

    lock.lock();
    job_running_ = false;
    if (!failure.empty()) {
      ++status_.rebuilds_failed;
      status_.last_failure = failure;
    } else if (done) {
      ++status_.rebuilds_done;
      consecutive_cancels_ = 0;
    } else {
      ++status_.rebuilds_cancelled;
    }
    job_wake_.notify_all();
  }
}

bool MapFollower::rebuildOnce() {
  const auto start = std::chrono::steady_clock::now();
  KeyframeStore::Snapshot snapshot;
  MapParams params;
  {
    std::shared_lock<std::shared_mutex> read(map_mutex_);
    std::lock_guard<std::mutex> lock(store_mutex_);
    params = map_.params();  // the live sensor model (dynamic_reconfigure may have changed it)
    snapshot = store_.snapshot();
    store_.hold(snapshot.after_sequence);
  }
  OccupancyMap rebuilt(params);
  if (!rebuildFromSnapshot(snapshot, rebuilt, &cancel_)) return false;

  // Frames that went into the live map since the snapshot are not in `rebuilt`: re-insert their kept clouds at
  // the rebuilt graph's correction, without the map's lock while there are many.
  const Eigen::Isometry3d& correction = snapshot.graph.map_T_fixed;
  std::uint64_t done_up_to = snapshot.after_sequence;
  std::uint64_t reinserted = 0;
  for (int round = 0; round < kMaxCatchUpRounds; ++round) {
    std::vector<RecentFrame> frames;
    {
      std::lock_guard<std::mutex> lock(store_mutex_);
      frames = store_.framesAfter(done_up_to);
    }
    if (frames.size() <= kFramesUnderLock) break;
    done_up_to = reinsertFrames(frames, correction, rebuilt, done_up_to);
    reinserted += frames.size();
    if (cancel_) return false;
  }

  std::unique_lock<std::shared_mutex> write(map_mutex_);
  std::vector<RecentFrame> frames;
  {
    std::lock_guard<std::mutex> lock(store_mutex_);
    frames = store_.framesAfter(done_up_to);
  }
  if (cancel_) return false;
  reinsertFrames(frames, correction, rebuilt, done_up_to);
  reinserted += frames.size();
  // Same parameters as the live map had when the snapshot was taken; a reconfigure since then applies to it too.
  rebuilt.setProbabilities(map_.params().prob_hit, map_.params().prob_miss);
  map_ = std::move(rebuilt);
  if (on_swapped_) on_swapped_();
  write.unlock();

  std::lock_guard<std::mutex> lock(job_mutex_);
  status_.frames_reinserted += reinserted;
  status_.last_rebuild_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  status_.last_rebuild_keyframes = snapshot.clouds.size();
  status_.map_revision = snapshot.graph.revision;
  return true;
}

}  // namespace octomap_sink
