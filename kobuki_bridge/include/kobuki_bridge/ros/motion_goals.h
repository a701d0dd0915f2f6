// The motion action's goals (kobuki_bridge/Motion): at most one is active and the driver runs it. Methods named
// ...Locked are called with the bridge's driver lock held; the others talk to actionlib and take the lock
// themselves where they need the driver, so no actionlib call ever runs under it.
#pragma once

#include <mutex>
#include <optional>
#include <string>

#include <actionlib/server/action_server.h>

#include "kobuki_bridge/MotionAction.h"
#include "kobuki_bridge/kobuki_driver.h"

namespace kobuki_bridge {
class MotionGoals {
 public:
  using Server = actionlib::ActionServer<MotionAction>;
  using GoalHandle = Server::GoalHandle;

  /// When `outcome` is set (the driver ended the motion), takes the active goal out and records the outcome's
  /// message in `last_result`; hand both to finish() once the lock is released.
  std::optional<GoalHandle> endLocked(const std::optional<MotionOutcome>& outcome, std::string& last_result);
  /// The active goal while the driver still runs it (for its feedback), else nothing.
  std::optional<GoalHandle> runningLocked(const KobukiDriver& driver) const;

  /// Reports a motion's end to its goal (if any) and to the log.
  static void finish(std::optional<GoalHandle> goal, const MotionOutcome& outcome);
  /// Publishes the distance or angle still to go of a running goal.
  static void publishRemaining(GoalHandle goal, double remaining);

  /// actionlib's callbacks: a new goal replaces the running one; a cancel ends it where it is.
  void onGoal(GoalHandle goal, KobukiDriver& driver, std::mutex& driver_mutex);
  void onCancel(GoalHandle goal, KobukiDriver& driver, std::mutex& driver_mutex);

 private:
  std::optional<GoalHandle> active_;
};
}  // namespace kobuki_bridge
