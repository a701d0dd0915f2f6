// kobuki_bridge/KobukiBridge: wires the Kobuki's serial link to ROS. The decisions (odometry,
// firmware check, watchdog, hazards, motion commands) live in KobukiDriver; this nodelet owns the
// serial port and an I/O thread, and turns driver state into messages, TF, diagnostics and actions.
#include <atomic>
#include <chrono>
#include <functional>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include <ros/ros.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>

#include "kobuki_bridge/ros/conversions.h"
#include "kobuki_bridge/ros/base_state_publisher.h"
#include "kobuki_bridge/ros/bridge_diagnostics.h"
#include "kobuki_bridge/ros/bridge_settings.h"
#include "kobuki_bridge/ros/motion_goals.h"
#include "kobuki_bridge/stop_on_signal.h"
#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/serial_port.h"

namespace kobuki_bridge {
namespace {
double steadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

class KobukiBridgeNodelet : public nodelet::Nodelet {
 public:
  ~KobukiBridgeNodelet() override;

 private:
  using Server = MotionGoals::Server;
  using GoalHandle = MotionGoals::GoalHandle;
  using SteadyClock = std::chrono::steady_clock;

  void onInit() override;
  void ioLoop();
  bool waitFor(double seconds);  ///< sleeps unless shutting down; false when stopping
  void handlePayload(const std::vector<uint8_t>& payload);
  void handleDisconnect(const std::string& reason);
  /// Best effort: a stop command while the port may still be writable (before a close, after an open).
  void writeStop(const char* when);
  void closePort();

  void cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg);

  /// Registers a diagnostic task that runs `check` under the driver's lock.
  void addDiagnostic(const std::string& name, std::function<void(diagnostics::Status&)> check);

  BridgeSettings settings_;  // parameters, fixed after onInit (see config/kobuki_bridge.yaml)

  // Driver state, shared by the I/O thread and the ROS callbacks.
  std::mutex mutex_;
  std::unique_ptr<KobukiDriver> driver_;
  MotionGoals goals_;
  Hazards last_hazards_;
  uint64_t last_watchdog_trips_ = 0;
  bool versions_logged_ = false;

  LinkState link_;  // written by the I/O thread; read by the diagnostics

  // Owned by the I/O thread only.
  SerialPort serial_;
  protocol::PacketFinder finder_;

  std::atomic<bool> stopping_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread io_thread_;

  std::unique_ptr<BaseStatePublisher> state_publisher_;
  ros::Subscriber cmd_vel_sub_;
  std::unique_ptr<Server> action_server_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diagnostics_timer_;
};

KobukiBridgeNodelet::~KobukiBridgeNodelet() {
  stopping_ = true;
  wake_.notify_all();
  if (io_thread_.joinable()) io_thread_.join();
  // Leave the base standing still.
  if (serial_.isOpen()) {
    writeStop("at shutdown");
    closePort();
  }
}

void KobukiBridgeNodelet::writeStop(const char* when) {
  const std::vector<uint8_t> stop = KobukiDriver::stopPacket();
  std::string error;
  if (!serial_.write(stop.data(), stop.size(), 50, error))
    NODELET_WARN("could not send the stop command %s: %s", when, error.c_str());
}

void KobukiBridgeNodelet::closePort() {
  stop_on_signal::disarm();
  serial_.close();
}

void KobukiBridgeNodelet::onInit() {
  std::vector<std::string> warnings;
  std::string limit_problems;
  settings_ = loadBridgeSettings(getPrivateNodeHandle(), warnings, limit_problems);
  for (const std::string& warning : warnings) NODELET_WARN("%s", warning.c_str());
  if (!limit_problems.empty())
    NODELET_ERROR(
        "parameters refused, the base will be held still until they are fixed and the bridge restarted: "
        "%s",
        limit_problems.c_str());
  driver_ = std::make_unique<KobukiDriver>(settings_.driver);
  ros::NodeHandle& nh = getNodeHandle();

  state_publisher_ = std::make_unique<BaseStatePublisher>(nh, settings_);
  cmd_vel_sub_ = nh.subscribe("cmd_vel", 1, &KobukiBridgeNodelet::cmdVelCallback, this);

  action_server_ = std::make_unique<Server>(
      nh, "motion", [this](GoalHandle goal) { goals_.onGoal(goal, *driver_, mutex_); },
      [this](GoalHandle goal) { goals_.onCancel(goal, *driver_, mutex_); }, false);
  action_server_->start();

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh, getPrivateNodeHandle(), getName());
  updater_->setHardwareID("Kobuki on " + settings_.port);
  addDiagnostic("Link", [this](diagnostics::Status& s) {
    diagnostics::link(link_, *driver_, settings_.port, settings_.link_timeout, s);
  });
  addDiagnostic("Battery", [this](diagnostics::Status& s) { diagnostics::battery(link_, settings_.battery, s); });
  addDiagnostic("Watchdog", [this](diagnostics::Status& s) {
    diagnostics::watchdog(*driver_, settings_.driver.cmd_vel_timeout, steadySeconds(), s);
  });
  addDiagnostic("Firmware", [this](diagnostics::Status& s) { diagnostics::firmware(*driver_, s); });
  addDiagnostic("Safety", [this](diagnostics::Status& s) { diagnostics::safety(*driver_, s); });
  addDiagnostic("Motion", [this](diagnostics::Status& s) { diagnostics::motion(link_, *driver_, s); });
  addDiagnostic("Parameters", [this](diagnostics::Status& s) { diagnostics::parameters(*driver_, s); });
  diagnostics_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_->update(); });

  NODELET_INFO("Kobuki bridge: port %s (115200 8N1 raw); publishes %s; subscribes %s; action %s",
               settings_.port.c_str(), state_publisher_->describe().c_str(), cmd_vel_sub_.getTopic().c_str(),
               nh.resolveName("motion").c_str());
  NODELET_INFO("Kobuki bridge: %s", describe(settings_).c_str());

  stop_on_signal::install(KobukiDriver::stopPacket());
  io_thread_ = std::thread(&KobukiBridgeNodelet::ioLoop, this);
}

void KobukiBridgeNodelet::addDiagnostic(const std::string& name, std::function<void(diagnostics::Status&)> check) {
  updater_->add(name, [this, check](diagnostics::Status& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    check(s);
  });
}

bool KobukiBridgeNodelet::waitFor(double seconds) {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return stopping_.load(); });
  return !stopping_;
}

void KobukiBridgeNodelet::ioLoop() {
  std::vector<uint8_t> payload;
  uint8_t buffer[256];
  SteadyClock::time_point opened_at;
  while (!stopping_) {
    if (!serial_.isOpen()) {
      std::string error;
      if (!serial_.open(settings_.port, kBaudRate, error)) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          link_.error = error;
        }
        NODELET_WARN_THROTTLE(5.0, "Kobuki not available: %s; retrying every %.1f s", error.c_str(),
                              settings_.retry_period);
        waitFor(settings_.retry_period);
        continue;
      }
      finder_.reset();
      opened_at = SteadyClock::now();
      stop_on_signal::arm(serial_.fileDescriptor());
      // Whatever the base last received (from us before a crash, or another program) stops now.
      writeStop("after opening the port");
      {
        std::lock_guard<std::mutex> lock(mutex_);
        driver_->connected(steadySeconds());
        link_.port_open = true;
        link_.error.clear();
        link_.connected_at = opened_at;
        versions_logged_ = false;
      }
      NODELET_INFO("opened %s; waiting for feedback", settings_.port.c_str());
    }

    std::size_t received = 0;
    std::string error;
    const SerialPort::ReadStatus status = serial_.read(buffer, sizeof(buffer), received, 20, error);
    if (status == SerialPort::ReadStatus::Disconnected) {
      handleDisconnect(error);
      continue;
    }
    if (status == SerialPort::ReadStatus::Data) {
      finder_.push(buffer, received);
      while (serial_.isOpen() && finder_.next(payload)) handlePayload(payload);
    }
    if (!serial_.isOpen()) continue;
    std::optional<SteadyClock::time_point> last_valid;
    std::optional<MotionOutcome> stale_outcome;
    std::optional<GoalHandle> stale_goal;
    std::vector<uint8_t> stale_stop;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      link_.finder = finder_.statistics();
      last_valid = link_.last_valid_packet;
      // Feedback stopped or carries no fresh sensors: abort a motion and stop the base now, not only
      // when (if ever) the next packet comes.
      const double now = steadySeconds();
      stale_outcome = driver_->checkTimeouts(now);
      stale_goal = goals_.endLocked(stale_outcome, link_.last_motion_result);
      const Twist2D& sent = driver_->lastCommand();
      if (driver_->sensorsStale(now) && (sent.linear != 0.0 || sent.angular != 0.0))
        stale_stop = driver_->commandPacket(now);  // a stop: stale data holds the base
    }
    if (stale_outcome) MotionGoals::finish(stale_goal, *stale_outcome);
    if (!stale_stop.empty()) {
      NODELET_WARN_THROTTLE(2.0, "no fresh sensor data for %.2f s: stopping the base", settings_.driver.sensor_timeout);
      std::string error;
      if (!serial_.write(stale_stop.data(), stale_stop.size(), 20, error)) {
        handleDisconnect("write failed: " + error);
        continue;
      }
    }
    const SteadyClock::time_point reference = last_valid && *last_valid > opened_at ? *last_valid : opened_at;
    const double silence = std::chrono::duration<double>(SteadyClock::now() - reference).count();
    if (silence > settings_.reconnect_timeout)
      handleDisconnect("no valid packet for " + std::to_string(silence).substr(0, 4) + " s");
  }
}

void KobukiBridgeNodelet::handleDisconnect(const std::string& reason) {
  // The link may be half dead (no valid packets in, or a failed write): try a stop before letting go,
  // because the firmware keeps driving at the last command it understood.
  writeStop("before closing the port");
  closePort();
  finder_.reset();
  std::optional<MotionOutcome> outcome;
  std::optional<GoalHandle> goal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    link_.port_open = false;
    link_.error = reason;
    ++link_.reconnects;
    outcome = driver_->disconnected(reason);
    goal = goals_.endLocked(outcome, link_.last_motion_result);
  }
  NODELET_WARN("lost the Kobuki on %s (%s); reconnecting", settings_.port.c_str(), reason.c_str());
  if (outcome) MotionGoals::finish(goal, *outcome);
}

void KobukiBridgeNodelet::handlePayload(const std::vector<uint8_t>& payload) {
  protocol::Feedback feedback;
  if (!protocol::parseFeedback(payload.data(), payload.size(), feedback)) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++link_.bad_payloads;
    NODELET_WARN_THROTTLE(5.0, "dropped a feedback packet whose sub-payloads do not add up (%lu so far)",
                          static_cast<unsigned long>(link_.bad_payloads));
    return;
  }
  if (!feedback.unknown_ids.empty())
    NODELET_DEBUG_THROTTLE(10.0, "skipped %zu unknown sub-payload(s), first id %u", feedback.unknown_ids.size(),
                           feedback.unknown_ids.front());
  if (!feedback.malformed_ids.empty())
    NODELET_WARN_THROTTLE(5.0, "skipped sub-payload id %u with an unexpected length", feedback.malformed_ids.front());

  const ros::Time stamp = ros::Time::now();  // message stamps only; every decision runs on the steady clock
  double now = 0.0;  // read under the lock: a cmd_vel stamped in between would look newer than "now"
  std::optional<MotionOutcome> outcome;
  std::optional<GoalHandle> goal;
  std::optional<double> remaining;
  BaseEstimates estimates;
  std::vector<uint8_t> command;
  Hazards hazards, previous_hazards;
  bool watchdog_tripped = false;
  FirmwareState firmware = FirmwareState::Unknown;
  bool log_versions = false;
  std::string hardware, firmware_text, uid;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    now = steadySeconds();
    link_.last_valid_packet = SteadyClock::now();
    outcome = driver_->handleFeedback(feedback, now);
    goal = outcome ? goals_.endLocked(outcome, link_.last_motion_result) : goals_.runningLocked(*driver_);
    if (goal && !outcome) remaining = driver_->motionRemaining();
    command = driver_->commandPacket(now);
    estimates = {driver_->odometry().pose(),  driver_->encoderOdometry().pose(),
                 driver_->odometry().twist(), driver_->encoderOdometry().twist(),
                 driver_->gyroHeading(),      driver_->gyroRate()};
    hazards = driver_->hazards();
    previous_hazards = last_hazards_;
    last_hazards_ = hazards;
    watchdog_tripped = driver_->watchdogTrips() != last_watchdog_trips_;
    last_watchdog_trips_ = driver_->watchdogTrips();
    firmware = driver_->firmwareState();
    firmware_text = driver_->firmwareVersion() ? driver_->firmwareVersion()->toString() : "?";
    if (firmware != FirmwareState::Unknown && !versions_logged_) {
      versions_logged_ = log_versions = true;
      hardware = driver_->hardwareVersion() ? driver_->hardwareVersion()->toString() : "?";
      uid = driver_->uniqueId() ? driver_->uniqueId()->toString() : "?";
    }
    if (feedback.basic_sensors) {
      link_.battery_voltage = feedback.basic_sensors->battery * protocol::kBatteryVoltageUnit;
      link_.charger = feedback.basic_sensors->charger;
    }
  }

  std::string error;
  if (stop_on_signal::terminating()) command = KobukiDriver::stopPacket();
  if (!serial_.write(command.data(), command.size(), 20, error)) {
    handleDisconnect("write failed: " + error);
    return;
  }

  if (log_versions) {
    if (firmware == FirmwareState::Accepted)
      NODELET_INFO("Kobuki hardware %s, firmware %s, id %s", hardware.c_str(), firmware_text.c_str(), uid.c_str());
    else
      NODELET_ERROR(
          "Kobuki firmware %s is not supported: this bridge speaks firmware major version 1 (e.g. 1.1.4, "
          "1.2.0). The base will not be driven and its odometry is not published. (hardware %s, id %s)",
          firmware_text.c_str(), hardware.c_str(), uid.c_str());
  }
  if (firmware == FirmwareState::Unknown &&
      std::chrono::duration<double>(SteadyClock::now() - link_.connected_at).count() > 2.0)
    NODELET_WARN_THROTTLE(5.0,
                          "the base streams feedback but has not reported its firmware version; it is held "
                          "still until it does");
  if (firmware == FirmwareState::Refused) {
    NODELET_ERROR_THROTTLE(10.0, "Kobuki firmware %s refused (major version must be 1); not driving",
                           firmware_text.c_str());
    if (outcome) MotionGoals::finish(goal, *outcome);
    return;
  }
  if (!(hazards == previous_hazards)) {
    if (hazards.any())
      NODELET_WARN("stopping the base: %s; motion into it is refused until it clears", hazards.describe().c_str());
    else
      NODELET_INFO("hazard cleared; motion allowed again");
  }
  if (watchdog_tripped) NODELET_WARN("no cmd_vel for %.2f s: stopping the base", settings_.driver.cmd_vel_timeout);

  state_publisher_->publish(feedback, estimates, stamp);

  if (outcome)
    MotionGoals::finish(goal, *outcome);
  else if (goal && remaining)
    MotionGoals::publishRemaining(*goal, *remaining);
}

void KobukiBridgeNodelet::cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg) {
  std::string reason;
  bool accepted;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    accepted = driver_->setVelocity(convert::fromTwist(*msg), steadySeconds(), &reason);
  }
  if (!accepted) NODELET_WARN_THROTTLE(2.0, "cmd_vel ignored: %s", reason.c_str());
}

}  // namespace kobuki_bridge

PLUGINLIB_EXPORT_CLASS(kobuki_bridge::KobukiBridgeNodelet, nodelet::Nodelet)
