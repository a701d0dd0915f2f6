#pragma once
// Several threads working on the newest input in parallel and handing their results on in input order: the
// front-end nodelet's workers. Input goes through one HandoverSlot, so a busy stage drops stale input instead
// of queueing it. No ROS.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "kinect_vo/handover_slot.h"

namespace kinect_vo {

/// `workers` threads take the newest input from a HandoverSlot, run `process` on it in parallel and give the
/// results to `deliver` one at a time, in the order the inputs were taken (so stamps never go backwards
/// downstream, however long each input takes).
/// An input offered while every worker is busy replaces the one waiting (offer() says so: a drop).
/// An exception escaping `process` or `deliver` is caught and counted in failures(): that input delivers
/// nothing, and the later ones are not held up. `Input` and `Output` are movable and default-constructible.
template <typename Input, typename Output>
class OrderedWorkers {
 public:
  struct Hooks {
    /// Once per worker thread, before its first input (e.g. a warm-up); may be empty.
    std::function<void(std::size_t worker)> prepare;
    /// The work on one input, in the worker's thread, in parallel with the other workers.
    std::function<Output(std::size_t worker, Input& input)> process;
    /// One result, one at a time, in the order the inputs were taken.
    std::function<void(Output& output)> deliver;
  };

  OrderedWorkers() = default;
  OrderedWorkers(const OrderedWorkers&) = delete;
  OrderedWorkers& operator=(const OrderedWorkers&) = delete;
  ~OrderedWorkers() { stop(); }

  /// Starts `workers` threads (at least one); call once.
  void start(std::size_t workers, Hooks hooks) {
    hooks_ = std::move(hooks);
    if (workers < 1) workers = 1;
    for (std::size_t i = 0; i < workers; ++i) threads_.emplace_back(&OrderedWorkers::loop, this, i);
  }

  /// Hands `input` to the next free worker. Returns true if it replaced an input no worker had taken yet.
  bool offer(Input&& input) { return slot_.putReplace(std::move(input)); }

  /// Stops and joins the workers: an input still waiting is not processed, results not yet delivered are
  /// not delivered. Idempotent.
  void stop() {
    {
      std::lock_guard<std::mutex> lock(turn_mutex_);
      stopping_ = true;
    }
    slot_.close();
    turn_.notify_all();
    for (std::thread& t : threads_)
      if (t.joinable()) t.join();
    threads_.clear();
  }

  std::size_t workers() const { return threads_.size(); }
  /// True once stop() has begun: nothing is delivered from then on.
  bool stopping() const {
    std::lock_guard<std::mutex> lock(turn_mutex_);
    return stopping_;
  }
  /// Inputs whose `process` or `deliver` threw.
  std::uint64_t failures() const {
    std::lock_guard<std::mutex> lock(turn_mutex_);
    return failures_;
  }

 private:
  void loop(std::size_t worker) {
    if (hooks_.prepare) {
      try {
        hooks_.prepare(worker);
      } catch (...) {
        // A failed preparation leaves a colder worker, not a dead one.
      }
    }
    Input input;
    std::uint64_t ticket = 0;
    while (slot_.take(input, ticket)) {
      {
        std::lock_guard<std::mutex> lock(turn_mutex_);
        if (stopping_) return;
      }
      Output output;
      bool ok = true;
      try {
        output = hooks_.process(worker, input);
      } catch (...) {
        ok = false;
      }
      input = Input();  // release the input's buffers before waiting for the turn
      std::unique_lock<std::mutex> lock(turn_mutex_);
      turn_.wait(lock, [&] { return stopping_ || delivered_ == ticket; });
      if (stopping_) return;
      if (ok) {
        lock.unlock();  // deliver without the lock: only the worker whose turn it is gets here
        try {
          hooks_.deliver(output);
        } catch (...) {
          ok = false;
        }
        lock.lock();
      }
      if (!ok) ++failures_;
      ++delivered_;
      lock.unlock();
      turn_.notify_all();
    }
  }

  Hooks hooks_;
  HandoverSlot<Input> slot_;
  std::vector<std::thread> threads_;
  mutable std::mutex turn_mutex_;
  std::condition_variable turn_;
  bool stopping_ = false;
  std::uint64_t delivered_ = 0;  // tickets whose turn is over (delivered, failed or skipped)
  std::uint64_t failures_ = 0;
};

}  // namespace kinect_vo
