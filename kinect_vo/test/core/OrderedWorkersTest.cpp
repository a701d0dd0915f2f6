#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/handover_slot.h"
#include "kinect_vo/ordered_workers.h"

using namespace kinect_vo;

namespace {

// A gate the test opens; workers wait at it. Generous wall-clock bounds only guard against a hang.
class Gate {
 public:
  void open() {
    {
      std::lock_guard<std::mutex> lock(m_);
      open_ = true;
    }
    cv_.notify_all();
  }
  bool wait() {
    std::unique_lock<std::mutex> lock(m_);
    return cv_.wait_for(lock, std::chrono::seconds(30), [&] { return open_; });
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  bool open_ = false;
};

// Records values in order, and lets the test wait for a count.
class Log {
 public:
  void add(int v) {
    {
      std::lock_guard<std::mutex> lock(m_);
      values_.push_back(v);
    }
    cv_.notify_all();
  }
  bool waitFor(std::size_t n) {
    std::unique_lock<std::mutex> lock(m_);
    return cv_.wait_for(lock, std::chrono::seconds(30), [&] { return values_.size() >= n; });
  }
  std::vector<int> values() {
    std::lock_guard<std::mutex> lock(m_);
    return values_;
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<int> values_;
};

}  // namespace

TEST(HandoverSlot, TakeCountsTheItemsTakenBeforeIt) {
  HandoverSlot<int> slot;
  std::uint64_t sequence = 99;
  int v = 0;
  slot.putReplace(10);
  ASSERT_TRUE(slot.take(v, sequence));
  EXPECT_EQ(v, 10);
  EXPECT_EQ(sequence, 0u);
  slot.putReplace(11);
  slot.putReplace(12);        // 11 is dropped, never taken: it gets no number
  ASSERT_TRUE(slot.take(v));  // the plain take counts too
  EXPECT_EQ(v, 12);
  slot.putReplace(13);
  ASSERT_TRUE(slot.take(v, sequence));
  EXPECT_EQ(v, 13);
  EXPECT_EQ(sequence, 2u);
  slot.close();
  EXPECT_FALSE(slot.take(v, sequence));
  EXPECT_EQ(sequence, 2u);
}

TEST(OrderedWorkers, DeliversInInputOrderWhenLaterInputsFinishFirst) {
  Gate release_first;
  Log started, finished, delivered;
  OrderedWorkers<int, int> workers;
  workers.start(3, {nullptr,
                    [&](std::size_t, int& in) {
                      started.add(in);
                      if (in == 0) {
                        EXPECT_TRUE(release_first.wait());
                      }
                      finished.add(in);
                      return in * 10;
                    },
                    [&](int& out) { delivered.add(out); }});
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(workers.offer(int(i)));
    ASSERT_TRUE(started.waitFor(static_cast<std::size_t>(i) + 1));  // taken before the next is offered
  }
  ASSERT_TRUE(finished.waitFor(2));         // 1 and 2 are done while 0 still works...
  EXPECT_TRUE(delivered.values().empty());  // ...and wait for it
  release_first.open();
  ASSERT_TRUE(delivered.waitFor(3));
  EXPECT_EQ(finished.values().back(), 0);
  EXPECT_EQ(delivered.values(), (std::vector<int>{0, 10, 20}));
  EXPECT_EQ(workers.failures(), 0u);
}

TEST(OrderedWorkers, InputOfferedWhileAllAreBusyReplacesTheWaitingOne) {
  Gate release;
  Log started, delivered;
  OrderedWorkers<int, int> workers;
  workers.start(1, {nullptr,
                    [&](std::size_t, int& in) {
                      started.add(in);
                      if (in == 0) {
                        EXPECT_TRUE(release.wait());
                      }
                      return in;
                    },
                    [&](int& out) { delivered.add(out); }});
  EXPECT_FALSE(workers.offer(0));
  ASSERT_TRUE(started.waitFor(1));
  EXPECT_FALSE(workers.offer(1));  // waits
  EXPECT_TRUE(workers.offer(2));   // 1 was stale: dropped
  EXPECT_TRUE(workers.offer(3));
  release.open();
  ASSERT_TRUE(delivered.waitFor(2));
  EXPECT_EQ(delivered.values(), (std::vector<int>{0, 3}));
}

TEST(OrderedWorkers, AThrowingInputDeliversNothingAndHoldsUpNoOne) {
  Log started, delivered;
  OrderedWorkers<int, int> workers;
  workers.start(2, {nullptr,
                    [&](std::size_t, int& in) {
                      started.add(in);
                      if (in == 1) throw std::runtime_error("bad input");
                      return in;
                    },
                    [&](int& out) {
                      if (out == 3) throw std::runtime_error("bad output");
                      delivered.add(out);
                    }});
  for (int i = 0; i < 5; ++i) {
    workers.offer(int(i));
    ASSERT_TRUE(started.waitFor(static_cast<std::size_t>(i) + 1));
  }
  ASSERT_TRUE(delivered.waitFor(3));
  workers.stop();
  EXPECT_EQ(delivered.values(), (std::vector<int>{0, 2, 4}));
  EXPECT_EQ(workers.failures(), 2u);
}

TEST(OrderedWorkers, PreparesEveryWorkerOnceBeforeItsFirstInput) {
  std::atomic<int> prepared{0};
  std::vector<int> prepared_by(4, 0);
  std::atomic<bool> processed_before_prepared{false};
  Log delivered;
  OrderedWorkers<int, int> workers;
  workers.start(4, {[&](std::size_t w) {
                      ++prepared_by[w];  // each worker touches only its own element
                      ++prepared;
                    },
                    [&](std::size_t w, int& in) {
                      if (prepared_by[w] != 1) processed_before_prepared = true;
                      return in;
                    },
                    [&](int& out) { delivered.add(out); }});
  EXPECT_EQ(workers.workers(), 4u);
  workers.offer(7);
  ASSERT_TRUE(delivered.waitFor(1));
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (prepared < 4 && std::chrono::steady_clock::now() < end) std::this_thread::yield();
  workers.stop();
  EXPECT_EQ(prepared.load(), 4);
  EXPECT_EQ(prepared_by, (std::vector<int>{1, 1, 1, 1}));
  EXPECT_FALSE(processed_before_prepared);
}

TEST(OrderedWorkers, StopReturnsWhileWorkersWaitForTheirTurnAndDeliversNoMore) {
  Gate never;  // opened only after stop, so input 0 never finishes first
  Log started, delivered;
  OrderedWorkers<int, int> workers;
  workers.start(2, {nullptr,
                    [&](std::size_t, int& in) {
                      started.add(in);
                      if (in == 0) never.wait();
                      return in;
                    },
                    [&](int& out) { delivered.add(out); }});
  workers.offer(0);
  ASSERT_TRUE(started.waitFor(1));
  workers.offer(1);
  ASSERT_TRUE(started.waitFor(2));  // 1 is done and waits for 0's turn
  std::thread opener([&] {
    // Only once stop() has begun (not after a fixed sleep, which a loaded machine can outlast): then input 0
    // may return, and stop() can join its worker.
    while (!workers.stopping()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    never.open();
  });
  workers.stop();
  opener.join();
  EXPECT_TRUE(delivered.values().empty());
  workers.offer(2);  // after stop: accepted into a closed slot that no worker takes any more
  EXPECT_TRUE(delivered.values().empty());
}
