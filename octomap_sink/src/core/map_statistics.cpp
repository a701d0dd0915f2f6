#include "octomap_sink/map_statistics.h"

#include <algorithm>

namespace octomap_sink {
void MapStatistics::frameSynced(bool dropped_oldest) {
  ++frames_synced_;
  if (dropped_oldest) ++frames_dropped_;
}

void MapStatistics::frameInserted(double insert_ms) {
  ++frames_inserted_;
  if (insert_ms_.size() < kTimingWindow)
    insert_ms_.push_back(insert_ms);
  else
    insert_ms_[insert_ms_next_] = insert_ms;
  insert_ms_next_ = (insert_ms_next_ + 1) % kTimingWindow;
}

void MapStatistics::setMapSize(const LeafCounts& counts, std::size_t memory_bytes) {
  leaf_counts_ = counts;
  memory_bytes_ = memory_bytes;
}

MapStatistics::Window MapStatistics::takeWindow(double now_s) {
  if (!have_window_) {
    have_window_ = true;
    window_start_s_ = now_s;
  }
  Window w;
  const double span = std::max(1e-3, now_s - window_start_s_);
  w.new_clouds = clouds_received_ - window_clouds_;
  w.new_inserted = frames_inserted_ - window_inserted_;
  w.new_rejected = frames_rejected_ - window_rejected_;
  w.insert_hz = double(w.new_inserted) / span;
  window_start_s_ = now_s;
  window_clouds_ = clouds_received_;
  window_inserted_ = frames_inserted_;
  window_rejected_ = frames_rejected_;
  return w;
}

void MapStatistics::takeInputCounts(std::uint64_t& clouds, std::uint64_t& synced) {
  clouds = clouds_received_ - watch_clouds_;
  synced = frames_synced_ - watch_synced_;
  watch_clouds_ = clouds_received_;
  watch_synced_ = frames_synced_;
}

double MapStatistics::medianInsertMs() const {
  if (insert_ms_.empty()) return 0.0;
  std::vector<double> sorted = insert_ms_;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  return sorted[sorted.size() / 2];
}

bool ProblemThrottle::shouldReport(const std::string& problem, std::chrono::steady_clock::time_point now) {
  if (reported_any_) {
    if (problem == last_problem_ && now - last_problem_time_ < std::chrono::seconds(5)) return false;
    if (now - last_any_time_ < std::chrono::seconds(1)) return false;
  }
  reported_any_ = true;
  last_problem_ = problem;
  last_problem_time_ = now;
  last_any_time_ = now;
  return true;
}
}  // namespace octomap_sink
