// The DatasetPlayer's lock-step gate: a frame is through only with its own status (and, when tracked and a map
// acknowledges, the map's word), in either order; a missing one times out and says which.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "kinect_vo/lockstep_gate.h"

using kinect_vo::LockstepGate;
using namespace std::chrono_literals;

TEST(LockstepGate, StatusOfTheFrameLetsItThrough) {
  LockstepGate gate;
  gate.expect(100);
  gate.statusArrived(100, true);
  EXPECT_EQ(gate.wait(1s), LockstepGate::Outcome::kThrough);
}

TEST(LockstepGate, AnotherFramesStatusDoesNot) {
  LockstepGate gate;
  gate.expect(200);
  gate.statusArrived(100, true);  // late, of the frame before (after its timeout)
  EXPECT_EQ(gate.wait(20ms), LockstepGate::Outcome::kNoStatus);
}

TEST(LockstepGate, TrackedFrameWaitsForTheMapInEitherOrder) {
  LockstepGate gate(true);
  gate.expect(300);
  gate.statusArrived(300, true);
  EXPECT_EQ(gate.wait(20ms), LockstepGate::Outcome::kNoMap);
  gate.mapTook(300);
  EXPECT_EQ(gate.wait(1s), LockstepGate::Outcome::kThrough);

  gate.expect(400);
  gate.mapTook(400);  // the map's callback ran first
  gate.statusArrived(400, true);
  EXPECT_EQ(gate.wait(1s), LockstepGate::Outcome::kThrough);

  gate.expect(500);  // a new frame forgets the last one's acknowledgements
  EXPECT_EQ(gate.wait(20ms), LockstepGate::Outcome::kNoStatus);
}

TEST(LockstepGate, UntrackedFrameOrNoMapNeedsOnlyTheStatus) {
  LockstepGate gate(true);
  gate.expect(600);
  gate.statusArrived(600, false);  // LOST / REJECTED frames never reach the map
  EXPECT_EQ(gate.wait(1s), LockstepGate::Outcome::kThrough);
  gate.setMapAcknowledges(false);
  gate.expect(700);
  gate.statusArrived(700, true);
  EXPECT_EQ(gate.wait(1s), LockstepGate::Outcome::kThrough);
}

TEST(LockstepGate, WakesFromAnotherThreadAndStops) {
  LockstepGate gate;
  gate.expect(800);
  std::thread status([&] {
    std::this_thread::sleep_for(20ms);
    gate.statusArrived(800, true);
  });
  EXPECT_EQ(gate.wait(30s), LockstepGate::Outcome::kThrough);  // long before the timeout
  status.join();
  gate.expect(900);
  std::thread stopper([&] {
    std::this_thread::sleep_for(20ms);
    gate.stop();
  });
  EXPECT_EQ(gate.wait(30s), LockstepGate::Outcome::kStopped);
  stopper.join();
}
