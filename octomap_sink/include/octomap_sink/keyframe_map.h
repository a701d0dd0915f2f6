#pragma once
// The map that follows the back-end (issue 15): the map server keeps a short ring of its recent frames'
// voxel-filtered clouds, turns those the back-end's keyframe graph names into keyframe clouds, and when the
// graph's poses move rebuilds the OctoMap from the keyframe clouds at the corrected poses in a background thread
// of low priority, then swaps it in whole. No ROS: the nodelet converts kinect_vo_msgs/KeyframeGraph into a
// KeyframePoses and wires the rest.
//
// Frames: poses arrive in the fixed frame (odom: the raw VO, vo/camera_pose); the graph's poses and its
// correction map_T_fixed are in the corrected frame (map). Once a graph has come the map is in the corrected
// frame: a live frame goes in at map_T_fixed x fixed_T_camera with the latest graph's correction.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "octomap_sink/keyframe_clouds.h"
#include "octomap_sink/occupancy_map.h"

namespace octomap_sink {

/// The back-end's keyframe graph as the map needs it (kinect_vo_msgs/KeyframeGraph without ROS).
struct KeyframePoses {
  std::uint64_t revision = 0;            ///< +1 whenever the corrected poses change [-]
  std::vector<std::int64_t> ids;         ///< keyframe ids, strictly ascending
  std::vector<double> stamps;            ///< keyframe stamps [s]
  std::vector<Eigen::Isometry3d> poses;  ///< map_T_camera of each keyframe (optical frame) [m, rad]
  Eigen::Isometry3d map_T_fixed = Eigen::Isometry3d::Identity();  ///< the newest keyframe's correction

  /// Keyframe `id`'s pose; false when the graph does not name it. O(log n): ids are ascending.
  bool poseOf(std::int64_t id, Eigen::Isometry3d& map_T_camera) const;
};

/// Empty when `graph` is usable, else the reason: array lengths disagree, ids not strictly ascending, a stamp not
/// finite, a pose or the correction with a non-finite value or a linear part that is not a rotation (within 1e-3).
std::string checkKeyframePoses(const KeyframePoses& graph);

struct KeyframeStoreParams {
  double voxel = 0.05;            ///< [m] voxel of the kept clouds (voxelFilterCloud)
  std::size_t max_points = 4000;  ///< [-] points per kept cloud at most (12 bytes each: 48 kB)
  /// [s] recent frames are kept this long (by stamp) so a keyframe the graph names after its frame went into the
  /// map still finds its cloud; a keyframe named before its cloud waits this long for it.
  double ring_seconds = 3.0;
  /// [-] recent frames kept at most, also while a rebuild holds them (see KeyframeStore::hold): bounds the ring's
  /// memory (x 48 kB) whatever the rebuild time.
  std::size_t max_recent_frames = 1800;
  /// [s] a frame and a keyframe of stamps this close are the same frame
  double stamp_tolerance = 1e-3;

  std::string validate() const;  ///< empty when usable, else the first bad field
};

/// One frame as it went into the live map.
struct RecentFrame {
  std::uint64_t sequence = 0;                                        ///< order of insertion into the live map, from 1
  double stamp = 0.0;                                                ///< [s]
  Eigen::Isometry3d fixed_T_camera = Eigen::Isometry3d::Identity();  ///< the pose as received (fixed frame)
  std::shared_ptr<const std::vector<float>> xyz;                     ///< voxel-filtered, camera frame
};

/// The keyframe clouds and the recent frames' clouds, and the latest graph. Not thread-safe (MapFollower locks).
class KeyframeStore {
 public:
  /// Throws std::invalid_argument when params.validate() is not empty.
  explicit KeyframeStore(const KeyframeStoreParams& params = KeyframeStoreParams());
  const KeyframeStoreParams& params() const { return params_; }

  /// voxelFilterCloud with the store's voxel and max_points. Pure: call it outside any lock.
  std::vector<float> filter(const float* xyz, std::size_t count, std::size_t stride_floats) const;

  /// A frame that went into the live map, in that order, with its filter()ed cloud: kept in the ring; a keyframe
  /// of its stamp that waits for its cloud gets it. Returns the frame's sequence number.
  std::uint64_t addFrame(double stamp, const Eigen::Isometry3d& fixed_T_camera, std::vector<float> voxel_xyz);

  struct GraphChange {
    std::size_t keyframes_added = 0;    ///< named for the first time, cloud found in the ring
    std::size_t keyframes_waiting = 0;  ///< named, their cloud not (yet) come
    std::size_t keyframes_dropped = 0;  ///< kept clouds the graph no longer names (forgotten)
    bool moved = false;                 ///< the revision changed: the map should be rebuilt
  };
  /// A graph that checkKeyframePoses() accepts (the caller checks; this one does not). The graph names every
  /// keyframe the back-end keeps: clouds of keyframes it no longer names are forgotten.
  GraphChange setGraph(KeyframePoses graph);
  bool hasGraph() const { return have_graph_; }
  const KeyframePoses& graph() const { return graph_; }
  /// map_T_fixed of the latest graph; identity before the first.
  Eigen::Isometry3d correction() const { return graph_.map_T_fixed; }

  /// What a rebuild needs; the points are shared, so this copies only the indices.
  struct Snapshot {
    KeyframeClouds clouds;
    KeyframePoses graph;
    std::uint64_t after_sequence = 0;  ///< frames after this one came after the snapshot
  };
  Snapshot snapshot() const;

  /// The recent frames inserted after `sequence`, oldest first.
  std::vector<RecentFrame> framesAfter(std::uint64_t sequence) const;
  /// While held, frames after `sequence` stay in the ring beyond ring_seconds (up to max_recent_frames), so a
  /// rebuild that began at `sequence` can re-insert them. One hold at a time; release() ends it.
  void hold(std::uint64_t sequence);
  void release() { held_after_ = kNotHeld; }

  const KeyframeClouds& keyframes() const { return keyframes_; }
  std::size_t recentFrames() const { return ring_.size(); }
  std::size_t recentBytes() const;  ///< heap bytes of the ring's points
  std::size_t keyframesWaiting() const { return waiting_.size(); }
  std::uint64_t keyframesMissed() const { return missed_; }    ///< named, but their cloud never came
  std::uint64_t heldFramesLost() const { return held_lost_; }  ///< held frames the ring's cap dropped
  std::uint64_t lastSequence() const { return sequence_; }

  /// Forgets every cloud and the graph (the map was reset).
  void clear();

 private:
  static constexpr std::uint64_t kNotHeld = ~std::uint64_t(0);
  void trim(double newest_stamp);
  /// The ring's frame of `stamp`, or nullptr.
  const RecentFrame* findRecent(double stamp) const;

  KeyframeStoreParams params_;
  std::deque<RecentFrame> ring_;
  std::map<std::int64_t, double> waiting_;  // keyframe id -> stamp, named before their cloud came
  std::set<std::int64_t> missed_ids_;       // named, cloud given up (counted once, not looked for again)
  KeyframeClouds keyframes_;
  KeyframePoses graph_;
  bool have_graph_ = false;
  std::uint64_t sequence_ = 0;
  std::uint64_t held_after_ = kNotHeld;
  std::uint64_t missed_ = 0, held_lost_ = 0;
};

/// Rebuilds `out` from the snapshot's keyframe clouds at its graph's poses (KeyframeClouds::rebuild).
bool rebuildFromSnapshot(const KeyframeStore::Snapshot& snapshot, OccupancyMap& out,
                         const std::atomic<bool>* cancel = nullptr, RebuildStats* stats = nullptr);

/// Inserts each frame's kept cloud into `map` at map_T_fixed x fixed_T_camera (frames whose pose the map refuses
/// are left out). Returns the last frame's sequence number, `after` when there is none.
std::uint64_t reinsertFrames(const std::vector<RecentFrame>& frames, const Eigen::Isometry3d& map_T_fixed,
                             OccupancyMap& map, std::uint64_t after);

/// Lowers the calling thread's priority to nice `nice` (setpriority on its thread id; Linux threads have their own
/// nice value) and reads it back. Returns an empty string when getpriority() then says `nice`, else the reason.
std::string lowerThisThreadPriority(int nice);

/// The map's side of the back-end: owns the KeyframeStore and a rebuild thread at nice 19, and swaps rebuilt maps
/// into the caller's map under the caller's map lock. Thread-safe.
///
/// A rebuild starts from a snapshot of the keyframe clouds and the graph; it builds a new map without holding the
/// map's lock, then re-inserts the frames that went into the live map since the snapshot (their kept clouds at the
/// rebuilt graph's correction), mostly outside the lock too, and finally takes the map's write lock for the last
/// few frames and the swap. A graph with a new revision cancels a rebuild still running and starts another.
class MapFollower {
 public:
  struct Status {
    std::size_t keyframes = 0;           ///< keyframe clouds kept [-]
    std::size_t keyframe_bytes = 0;      ///< their points [bytes]
    std::size_t recent_frames = 0;       ///< recent frames' clouds in the ring [-]
    std::size_t recent_bytes = 0;        ///< [bytes]
    std::size_t keyframes_waiting = 0;   ///< named, cloud not come yet [-]
    std::uint64_t keyframes_missed = 0;  ///< named, cloud never came [-]
    std::uint64_t rebuilds_started = 0, rebuilds_done = 0, rebuilds_cancelled = 0, rebuilds_failed = 0;
    std::uint64_t frames_reinserted = 0;  ///< live frames re-inserted into rebuilt maps [-]
    std::uint64_t held_frames_lost = 0;   ///< frames a rebuild could not re-insert (ring cap) [-]
    double last_rebuild_ms = 0.0;         ///< wall time of the last completed rebuild, snapshot to swap [ms]
    std::size_t last_rebuild_keyframes = 0;
    std::uint64_t map_revision = 0;    ///< graph revision the map was last rebuilt at; 0: never
    std::uint64_t graph_revision = 0;  ///< latest graph's revision
    bool have_graph = false;
    std::string priority;      ///< "nice 19", or why the rebuild thread could not be lowered
    std::string last_failure;  ///< what the last failed rebuild threw
  };

  /// `map` and `map_mutex` are the caller's and must outlive this object. `on_swapped` is called with the map's
  /// write lock held right after a swap (e.g. to bump the map's revision). With `background` false no thread is
  /// started and nothing is rebuilt on a new revision (rebuild/enabled off): the keyframe clouds are still kept so
  /// that rebuildNow() works. Throws std::invalid_argument for bad params.
  MapFollower(OccupancyMap& map, std::shared_mutex& map_mutex, const KeyframeStoreParams& params, bool background,
              std::function<void()> on_swapped = {});
  /// Cancels a running rebuild and joins the thread.
  ~MapFollower();
  MapFollower(const MapFollower&) = delete;
  MapFollower& operator=(const MapFollower&) = delete;

  /// voxelFilterCloud with the store's parameters. Pure: call it before taking the map's lock.
  std::vector<float> filter(const float* xyz, std::size_t count, std::size_t stride_floats) const;
  /// A frame just inserted into the map; the caller holds the map's WRITE lock, so the order of frames in the
  /// ring is the order they went into the map (what a rebuild relies on to re-insert the right ones).
  void frameInserted(double stamp, const Eigen::Isometry3d& fixed_T_camera, std::vector<float> voxel_xyz);

  /// A checked graph (checkKeyframePoses). Starts a background rebuild when the revision changed.
  KeyframeStore::GraphChange setGraph(KeyframePoses graph);
  bool hasGraph() const;
  /// map_T_fixed of the latest graph (identity before one): where a live frame goes.
  Eigen::Isometry3d correction() const;
  /// Where a live frame at `fixed_T_camera` goes: correction() x fixed_T_camera once a graph came, before that
  /// `fixed_T_camera` itself (the same bits as without a back-end).
  Eigen::Isometry3d toMap(const Eigen::Isometry3d& fixed_T_camera) const;

  /// The map from the keyframe clouds at the latest graph's poses, in the calling thread (deterministic: save_map
  /// and the offline runner's final map). False (and `out` reset) without a graph. `revision`: the graph's revision
  /// it was rebuilt at.
  bool rebuildNow(OccupancyMap& out, RebuildStats* stats = nullptr, std::uint64_t* revision = nullptr) const;

  /// Cancels a rebuild and forgets every cloud and the graph; call it with the map's write lock NOT held.
  void clear();
  /// Blocks until no rebuild runs or waits, or `timeout` passed; true when idle (tests, shutdown).
  bool waitIdle(std::chrono::milliseconds timeout);
  Status status() const;

 private:
  void rebuildLoop();
  /// One rebuild; false when cancelled.
  bool rebuildOnce();

  OccupancyMap& map_;
  std::shared_mutex& map_mutex_;
  std::function<void()> on_swapped_;
  const bool background_;

  // Lock order: map_mutex_, then store_mutex_, then job_mutex_.
  mutable std::mutex store_mutex_;
  KeyframeStore store_;

  mutable std::mutex job_mutex_;
  std::condition_variable job_wake_;
  bool job_requested_ = false, job_running_ = false, stopping_ = false;
  int consecutive_cancels_ = 0;  // running rebuilds cancelled by a newer revision since the last one done
  std::atomic<bool> cancel_{false};
  Status status_;  // counters under job_mutex_; the store's part is filled in status()

  std::thread thread_;
};

}  // namespace octomap_sink
