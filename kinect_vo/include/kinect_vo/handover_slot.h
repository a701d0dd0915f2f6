#pragma once
// A one-item hand-over between two threads: the offline pipeline's stages and the front-end nodelet's
// workers (through OrderedWorkers) pass the latest item through it. No ROS.

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>

namespace kinect_vo {

/// A one-item hand-over between two threads.
template <typename T>
class HandoverSlot {
 public:
  /// Waits until the slot is free, then fills it. Returns false once closed.
  bool putWait(T&& item) {
    std::unique_lock<std::mutex> lock(mutex_);
    freed_.wait(lock, [&] { return closed_ || !item_; });
    if (closed_) return false;
    item_ = std::move(item);
    filled_.notify_one();
    return true;
  }
  /// Fills the slot at once; a waiting item that nobody took yet is dropped. Returns true if one was dropped.
  bool putReplace(T&& item) {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool dropped = item_.has_value();
    item_ = std::move(item);
    filled_.notify_one();
    return dropped;
  }
  /// Waits for an item. Returns false when closed and empty.
  bool take(T& out) {
    std::uint64_t sequence = 0;
    return take(out, sequence);
  }
  /// Waits for an item, and tells how many items were taken before it (0, 1, 2, ...). Several takers that
  /// process in parallel use `sequence` to hand their results on in the order the items were taken: it is
  /// counted under the slot's lock, where a count kept by the takers could come out of order.
  bool take(T& out, std::uint64_t& sequence) {
    std::unique_lock<std::mutex> lock(mutex_);
    filled_.wait(lock, [&] { return closed_ || item_; });
    if (!item_) return false;
    out = std::move(*item_);
    item_.reset();
    sequence = taken_++;
    freed_.notify_one();
    return true;
  }
  /// Wakes everyone; takes still drain a waiting item.
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    filled_.notify_all();
    freed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable filled_, freed_;
  std::optional<T> item_;
  std::uint64_t taken_ = 0;
  bool closed_ = false;
};

}  // namespace kinect_vo
