#include "kobuki_bridge/ros/motion_goals.h"

#include <ros/console.h>

namespace kobuki_bridge {
std::optional<MotionGoals::GoalHandle> MotionGoals::endLocked(const std::optional<MotionOutcome>& outcome,
                                                              std::string& last_result) {
  if (!outcome) return std::nullopt;
  std::optional<GoalHandle> goal = active_;
  active_.reset();
  last_result = outcome->message;
  return goal;
}

std::optional<MotionGoals::GoalHandle> MotionGoals::runningLocked(const KobukiDriver& driver) const {
  if (driver.motionRunning() && active_) return active_;
  return std::nullopt;
}

void MotionGoals::finish(std::optional<GoalHandle> goal, const MotionOutcome& outcome) {
  if (outcome.succeeded)
    ROS_INFO("motion command done: %s (%.4f)", outcome.message.c_str(), outcome.progress);
  else
    ROS_WARN("motion command aborted: %s", outcome.message.c_str());
  if (!goal) return;
  MotionResult result;
  result.success = outcome.succeeded;
  result.message = outcome.message;
  result.achieved = outcome.progress;
  const uint8_t status = goal->getGoalStatus().status;
  if (status == actionlib_msgs::GoalStatus::PREEMPTING || status == actionlib_msgs::GoalStatus::RECALLING)
    goal->setCanceled(result, outcome.message);
  else if (outcome.succeeded)
    goal->setSucceeded(result, outcome.message);
  else
    goal->setAborted(result, outcome.message);
}

void MotionGoals::publishRemaining(GoalHandle goal, double remaining) {
  if (goal.getGoalStatus().status != actionlib_msgs::GoalStatus::ACTIVE) return;
  MotionFeedback feedback;
  feedback.remaining = remaining;
  goal.publishFeedback(feedback);
}

void MotionGoals::onGoal(GoalHandle goal, KobukiDriver& driver, std::mutex& driver_mutex) {
  const MotionGoalConstPtr request = goal.getGoal();
  std::optional<GoalHandle> preempted;
  std::optional<MotionOutcome> preempted_outcome;
  std::string error;
  bool started = false;
  {
    std::lock_guard<std::mutex> lock(driver_mutex);
    if (active_) {
      // A new goal replaces the running one.
      preempted = active_;
      active_.reset();
      preempted_outcome = driver.cancelMotion("preempted by a new goal");
    }
    switch (request->command) {
      case MotionGoal::MOVE_STRAIGHT:
        started = driver.startStraight(request->amount, error);
        break;
      case MotionGoal::ROTATE_CCW:
        started = driver.startRotate(request->amount, RotationDirection::CounterClockwise, error);
        break;
      case MotionGoal::ROTATE_CW:
        started = driver.startRotate(request->amount, RotationDirection::Clockwise, error);
        break;
      default:
        error = "unknown command " + std::to_string(request->command);
        break;
    }
    if (started) active_ = goal;
  }
  if (preempted) {
    MotionResult result;
    result.message = "preempted by a new goal";
    result.achieved = preempted_outcome ? preempted_outcome->progress : 0.0;
    preempted->setCanceled(result, result.message);
  }
  if (started) {
    goal.setAccepted();
    ROS_INFO("motion command %u accepted (amount %.4f)", request->command, request->amount);
  } else {
    MotionResult result;
    result.message = error;
    goal.setRejected(result, error);
    ROS_WARN("motion command %u refused: %s", request->command, error.c_str());
  }
}

void MotionGoals::onCancel(GoalHandle goal, KobukiDriver& driver, std::mutex& driver_mutex) {
  std::optional<MotionOutcome> outcome;
  {
    std::lock_guard<std::mutex> lock(driver_mutex);
    if (!active_ || !(*active_ == goal)) return;
    active_.reset();
    outcome = driver.cancelMotion("cancelled");
  }
  MotionResult result;
  result.message = "cancelled";
  result.achieved = outcome ? outcome->progress : 0.0;
  goal.setCanceled(result, result.message);
}
}  // namespace kobuki_bridge
