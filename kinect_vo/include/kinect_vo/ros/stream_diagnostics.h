#pragma once
// Frequency and timestamp diagnostics of a nodelet's main output, plus the nodelet's own status lines.

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/publisher.h>
#include <diagnostic_updater/update_functions.h>
#include <ros/node_handle.h>
#include <ros/wall_timer.h>

namespace kinect_vo {

class StreamDiagnostics {
 public:
  /// Publishes on /diagnostics under `name` (the nodelet's name) once a second: the frequency of tick() calls
  /// against [min_hz, max_hz] [Hz] and the age of the ticked stamps against [-1 s, max_delay_s] [s].
  void start(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name, const std::string& topic,
             double min_hz, double max_hz, double max_delay_s);

  /// One output message with this stamp went out. Thread-safe.
  void tick(const ros::Time& stamp);

  /// Adds a status line of the nodelet's own (called from the diagnostics timer).
  void add(const std::string& name, std::function<void(diagnostic_updater::DiagnosticStatusWrapper&)> task);

 private:
  double min_hz_ = 0.0, max_hz_ = 0.0;
  std::atomic<bool> ticked_{false};
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<diagnostic_updater::TopicDiagnostic> topic_;
  ros::WallTimer timer_;
};

}  // namespace kinect_vo
