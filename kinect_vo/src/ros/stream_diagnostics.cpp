#include "kinect_vo/ros/stream_diagnostics.h"

namespace kinect_vo {

void StreamDiagnostics::start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name,
                              const std::string& topic, double min_hz, double max_hz, double max_delay_s) {
  min_hz_ = min_hz;
  max_hz_ = max_hz;
  updater_.reset(new diagnostic_updater::Updater(nh, pnh, name));
  updater_->setHardwareID("none");
  topic_.reset(new diagnostic_updater::TopicDiagnostic(
      topic, *updater_, diagnostic_updater::FrequencyStatusParam(&min_hz_, &max_hz_, 0.1, 10),
      diagnostic_updater::TimeStampStatusParam(-1.0, max_delay_s)));
  // A wall timer fires with sim time too; the updater itself publishes at most once per (ROS) second.
  timer_ = nh.createWallTimer(ros::WallDuration(0.5), [this](const ros::WallTimerEvent&) { updater_->update(); });
}

void StreamDiagnostics::tick(const ros::Time& stamp) {
  if (!topic_) return;
  // The frequency window starts at construction; under sim time that is often 0, before the first /clock, and a
  // window from 0 to the bag's time reads as 0 Hz for the first ten updates. Restart it with the first message.
  if (!ticked_.exchange(true)) topic_->clear_window();
  topic_->tick(stamp);
}

void StreamDiagnostics::add(const std::string& name,
                            std::function<void(diagnostic_updater::DiagnosticStatusWrapper&)> task) {
  if (updater_) updater_->add(name, task);
}

}  // namespace kinect_vo
