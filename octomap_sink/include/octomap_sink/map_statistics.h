// What a map server counts for its diagnostics and input watchdog: clouds, synchronised frames, insertions,
// refusals and drops, the last insertion times, and the map's size. Not thread-safe: the owner locks.
// Also the throttle that keeps a peer sending bad frames from flooding the log. ROS-free.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "octomap_sink/occupancy_map.h"

namespace octomap_sink {
class MapStatistics {
 public:
  /// Insertion times kept for the median [-].
  static constexpr std::size_t kTimingWindow = 100;

  void cloudReceived() { ++clouds_received_; }
  void frameSynced(bool dropped_oldest);
  void frameInserted(double insert_ms);
  void frameRejected() { ++frames_rejected_; }
  void setMapSize(const LeafCounts& counts, std::size_t memory_bytes);

  /// What happened since the previous call (for rates and the diagnostic's level).
  struct Window {
    double insert_hz = 0.0;  ///< [Hz]
    std::uint64_t new_clouds = 0, new_inserted = 0, new_rejected = 0;
  };
  Window takeWindow(double now_s);
  /// Clouds and synchronised frames since the previous call (the input watchdog's own window).
  void takeInputCounts(std::uint64_t& clouds, std::uint64_t& synced);

  double medianInsertMs() const;  ///< over the last kTimingWindow insertions; 0 before the first [ms]
  std::uint64_t cloudsReceived() const { return clouds_received_; }
  std::uint64_t framesSynced() const { return frames_synced_; }
  std::uint64_t framesInserted() const { return frames_inserted_; }
  std::uint64_t framesRejected() const { return frames_rejected_; }
  std::uint64_t framesDropped() const { return frames_dropped_; }
  const LeafCounts& leafCounts() const { return leaf_counts_; }
  std::size_t memoryBytes() const { return memory_bytes_; }

 private:
  std::vector<double> insert_ms_;  // ring of the last kTimingWindow insertion times [ms]
  std::size_t insert_ms_next_ = 0;
  std::uint64_t clouds_received_ = 0, frames_synced_ = 0, frames_inserted_ = 0;
  std::uint64_t frames_rejected_ = 0, frames_dropped_ = 0;
  LeafCounts leaf_counts_;
  std::size_t memory_bytes_ = 0;
  bool have_window_ = false;
  double window_start_s_ = 0.0;
  std::uint64_t window_clouds_ = 0, window_inserted_ = 0, window_rejected_ = 0;
  std::uint64_t watch_clouds_ = 0, watch_synced_ = 0;
};

/// Says whether a problem should be logged now: a repeat of the last one every 5 s, a new one at once but at
/// most one a second, so a peer alternating bad frames cannot flood the log. On the steady clock: a bag that
/// loops or a clock step must neither silence nor unthrottle it.
class ProblemThrottle {
 public:
  bool shouldReport(const std::string& problem, std::chrono::steady_clock::time_point now);

 private:
  std::string last_problem_;
  std::chrono::steady_clock::time_point last_problem_time_{}, last_any_time_{};
  bool reported_any_ = false;
};
}  // namespace octomap_sink
