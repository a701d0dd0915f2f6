#pragma once
// The DatasetPlayer's lock-step mode: the next frame goes out only when the graph is through with the last one,
// so nothing is dropped on the way and the graph sees exactly the frames an offline run sees. No ROS: the
// player feeds it from its subscriptions, a test drives it directly.
//
// A frame is through when the pose estimator's status of its stamp arrived and, when that status says the frame
// was tracked and a map takes frames, the map's acknowledgement of the same stamp arrived too (untracked frames
// never reach the map). The two may arrive in either order (they come through different callbacks).

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace kinect_vo {

class LockstepGate {
 public:
  enum class Outcome { kThrough, kNoStatus, kNoMap, kStopped };

  /// `map_acknowledges`: a map is there and acknowledges every frame it takes (wait for it on tracked frames).
  explicit LockstepGate(bool map_acknowledges = false) : map_acknowledges_(map_acknowledges) {}

  void setMapAcknowledges(bool on) {
    std::lock_guard<std::mutex> lock(mutex_);
    map_acknowledges_ = on;
  }

  /// The frame of `stamp_ns` [ns] is about to be published: forget everything about the one before.
  void expect(std::int64_t stamp_ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    expected_ = stamp_ns;
    have_status_ = have_map_ = tracked_ = false;
  }

  /// The status of a frame arrived; `tracked`: the frame got a pose, so it goes into the map.
  void statusArrived(std::int64_t stamp_ns, bool tracked) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stamp_ns != expected_) return;  // an old frame's, late (after a timeout): not this one's
      have_status_ = true;
      tracked_ = tracked;
    }
    wake_.notify_all();
  }

  /// The map took (inserted or refused) the frame of `stamp_ns`.
  void mapTook(std::int64_t stamp_ns) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stamp_ns != expected_) return;
      have_map_ = true;
    }
    wake_.notify_all();
  }

  /// Blocks until the expected frame is through, `timeout` passed (then says what is missing) or stop().
  Outcome wait(std::chrono::steady_clock::duration timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool through = wake_.wait_for(lock, timeout, [this] { return stopped_ || throughLocked(); });
    if (stopped_) return Outcome::kStopped;
    if (through) return Outcome::kThrough;
    return have_status_ ? Outcome::kNoMap : Outcome::kNoStatus;
  }

  /// Ends every wait at once (unloading).
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopped_ = true;
    }
    wake_.notify_all();
  }

 private:
  bool throughLocked() const { return have_status_ && (!tracked_ || !map_acknowledges_ || have_map_); }

  std::mutex mutex_;
  std::condition_variable wake_;
  bool map_acknowledges_;
  std::int64_t expected_ = -1;
  bool have_status_ = false, have_map_ = false, tracked_ = false, stopped_ = false;
};

}  // namespace kinect_vo
