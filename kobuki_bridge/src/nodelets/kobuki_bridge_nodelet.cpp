// kobuki_bridge/KobukiBridge: wires the Kobuki's serial link to ROS. The decisions (odometry,
// firmware check, watchdog, hazards, motion commands) live in KobukiDriver; this nodelet owns the
// serial port and an I/O thread, and turns driver state into messages, TF, diagnostics and actions.
#include <atomic>
#include <chrono>
#include <csignal>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include <unistd.h>

#include <ros/ros.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include <actionlib/server/action_server.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/Twist.h>
#include <tf2_ros/transform_broadcaster.h>

#include "kobuki_bridge/MotionAction.h"
#include "kobuki_bridge/ros/conversions.h"
#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"
#include "kobuki_bridge/serial_port.h"

namespace kobuki_bridge
{
namespace
{
// SIGTERM (roslaunch's second step, systemd, kill) ends the process without unloading the nodelet, so
// the destructor's stop would never be written. The handler writes the stop itself: write() is
// async-signal-safe, the bytes are fixed, and the descriptor is published only while the port is open.
// (SIGINT needs none of this: roscpp turns it into a shutdown that unloads the nodelet.)
std::atomic<int> g_stop_fd{-1};
// Set by the handler before it writes its stop: from then on the I/O thread sends only stops, so no command it
// had already built can follow the handler's stop onto the wire.
std::atomic<bool> g_terminating{false};
uint8_t g_stop_packet[16];
std::size_t g_stop_packet_size = 0;
struct sigaction g_previous_sigterm;

void writeStopAndTerminate(int signal)
{
  g_terminating = true;
  const int fd = g_stop_fd.load();
  if (fd >= 0 && g_stop_packet_size > 0)
  {
    const ssize_t written = ::write(fd, g_stop_packet, g_stop_packet_size);
    (void)written;  // nothing more can be done from here
  }
  // Then whatever would have happened without us.
  sigaction(signal, &g_previous_sigterm, nullptr);
  raise(signal);
}

void installStopOnSigterm()
{
  static bool installed = false;
  if (installed)
    return;
  installed = true;
  const std::vector<uint8_t> stop = KobukiDriver::stopPacket();
  g_stop_packet_size = std::min(stop.size(), sizeof(g_stop_packet));
  std::copy(stop.begin(), stop.begin() + g_stop_packet_size, g_stop_packet);
  struct sigaction action = {};
  action.sa_handler = writeStopAndTerminate;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  sigaction(SIGTERM, &action, &g_previous_sigterm);
}

double steadySeconds() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
}  // namespace

class KobukiBridgeNodelet : public nodelet::Nodelet
{
public:
  ~KobukiBridgeNodelet() override;

private:
  using Server = actionlib::ActionServer<MotionAction>;
  using GoalHandle = Server::GoalHandle;
  using SteadyClock = std::chrono::steady_clock;

  void onInit() override;
  void loadParameters();
  void ioLoop();
  bool waitFor(double seconds);  ///< sleeps unless shutting down; false when stopping
  void handlePayload(const std::vector<uint8_t>& payload);
  void handleDisconnect(const std::string& reason);
  /// Best effort: a stop command while the port may still be writable (before a close, after an open).
  void writeStop(const char* when);
  void closePort();
  void publishFeedback(const protocol::Feedback& feedback, const ros::Time& stamp);
  void finishGoal(std::optional<GoalHandle> goal, const MotionOutcome& outcome);

  void cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg);
  void goalCallback(GoalHandle goal);
  void cancelCallback(GoalHandle goal);

  void diagnoseLink(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseBattery(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseWatchdog(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseFirmware(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseSafety(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseMotion(diagnostic_updater::DiagnosticStatusWrapper& stat);
  void diagnoseParameters(diagnostic_updater::DiagnosticStatusWrapper& stat);

  // Parameters (see config/kobuki_bridge.yaml).
  std::string port_;
  std::string odom_frame_, base_frame_, imu_frame_;
  bool publish_tf_ = true;
  bool publish_encoder_odom_ = false;
  double link_timeout_ = 0.1;
  double reconnect_timeout_ = 1.0;
  double retry_period_ = 0.5;
  convert::Covariances covariances_;
  convert::BatteryThresholds battery_;
  DriverConfig driver_config_;

  // Driver state, shared by the I/O thread and the ROS callbacks.
  std::mutex mutex_;
  std::unique_ptr<KobukiDriver> driver_;
  std::optional<GoalHandle> active_goal_;
  std::string last_motion_result_;
  Hazards last_hazards_;
  uint64_t last_watchdog_trips_ = 0;
  bool versions_logged_ = false;

  // Link state (written by the I/O thread; read by diagnostics under mutex_).
  bool port_open_ = false;
  std::string link_error_ = "not opened yet";
  std::optional<SteadyClock::time_point> last_valid_packet_;
  SteadyClock::time_point connected_at_;
  uint64_t reconnects_ = 0;
  uint64_t bad_payloads_ = 0;
  protocol::PacketFinder::Statistics finder_stats_;
  double battery_voltage_ = -1.0;
  uint8_t charger_ = 0;

  // Owned by the I/O thread only.
  SerialPort serial_;
  protocol::PacketFinder finder_;
  ros::Time last_battery_publish_;

  std::atomic<bool> stopping_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread io_thread_;

  ros::Publisher odom_pub_, encoder_odom_pub_, imu_pub_, imu_raw_pub_, sensors_pub_, battery_pub_;
  ros::Subscriber cmd_vel_sub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  std::unique_ptr<Server> action_server_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  ros::Timer diagnostics_timer_;
};

KobukiBridgeNodelet::~KobukiBridgeNodelet()
{
  stopping_ = true;
  wake_.notify_all();
  if (io_thread_.joinable())
    io_thread_.join();
  // Leave the base standing still.
  if (serial_.isOpen())
  {
    writeStop("at shutdown");
    closePort();
  }
}

void KobukiBridgeNodelet::writeStop(const char* when)
{
  const std::vector<uint8_t> stop = KobukiDriver::stopPacket();
  std::string error;
  if (!serial_.write(stop.data(), stop.size(), 50, error))
    NODELET_WARN("could not send the stop command %s: %s", when, error.c_str());
}

void KobukiBridgeNodelet::closePort()
{
  g_stop_fd = -1;
  serial_.close();
}

void KobukiBridgeNodelet::loadParameters()
{
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.param("port", port_, std::string("/dev/kobuki"));
  const std::pair<const char*, std::string*> frames[] = {
      {"odom_frame", &odom_frame_}, {"base_frame", &base_frame_}, {"imu_frame", &imu_frame_}};
  const char* const defaults[] = {"odom", "base_footprint", "base_link"};
  for (std::size_t i = 0; i < 3; ++i)
  {
    const auto& [name, frame] = frames[i];
    pnh.param(name, *frame, std::string(defaults[i]));
    const std::string normalised = convert::normaliseFrameId(*frame);
    if (normalised.empty())
    {
      NODELET_WARN("%s '%s' names no frame; using %s", name, frame->c_str(), defaults[i]);
      *frame = defaults[i];
    }
    else if (normalised != *frame)
    {
      NODELET_WARN("%s '%s' starts with '/'; using '%s' (tf2 frame ids are relative)", name, frame->c_str(),
                   normalised.c_str());
      *frame = normalised;
    }
  }
  pnh.param("publish_tf", publish_tf_, true);
  pnh.param("publish_encoder_odom", publish_encoder_odom_, false);

  OdometryConfig& odo = driver_config_.odometry;
  std::string heading;
  pnh.param("odometry/heading_source", heading, std::string("gyro"));
  if (heading == "encoder")
    odo.heading_source = HeadingSource::Encoder;
  else
  {
    if (heading != "gyro")
      NODELET_WARN("odometry/heading_source '%s' is neither 'gyro' nor 'encoder'; using gyro", heading.c_str());
    odo.heading_source = HeadingSource::Gyro;
  }
  pnh.param("odometry/max_plausible_wheel_speed", odo.max_plausible_wheel_speed, odo.max_plausible_wheel_speed);
  pnh.param("odometry/max_plausible_angular_speed", odo.max_plausible_angular_speed, odo.max_plausible_angular_speed);
  pnh.param("odometry/max_sample_gap", odo.max_sample_gap, odo.max_sample_gap);
  pnh.param("robot/wheel_base", odo.wheel_base, odo.wheel_base);
  pnh.param("robot/wheel_radius", odo.wheel_radius, odo.wheel_radius);
  pnh.param("robot/ticks_per_wheel_revolution", odo.ticks_per_wheel_revolution, odo.ticks_per_wheel_revolution);

  pnh.param("cmd_vel/timeout", driver_config_.cmd_vel_timeout, driver_config_.cmd_vel_timeout);
  pnh.param("cmd_vel/max_linear_speed", driver_config_.max_linear_speed, driver_config_.max_linear_speed);
  pnh.param("cmd_vel/max_angular_speed", driver_config_.max_angular_speed, driver_config_.max_angular_speed);
  pnh.param("sensor_timeout", driver_config_.sensor_timeout, driver_config_.sensor_timeout);

  MotionConfig& m = driver_config_.motion;
  pnh.param("motion/max_linear_speed", m.max_linear_speed, m.max_linear_speed);
  pnh.param("motion/max_angular_speed", m.max_angular_speed, m.max_angular_speed);
  pnh.param("motion/linear_acceleration", m.linear_acceleration, m.linear_acceleration);
  pnh.param("motion/angular_acceleration", m.angular_acceleration, m.angular_acceleration);
  pnh.param("motion/linear_gain", m.linear_gain, m.linear_gain);
  pnh.param("motion/angular_gain", m.angular_gain, m.angular_gain);
  pnh.param("motion/heading_gain", m.heading_gain, m.heading_gain);
  pnh.param("motion/max_heading_correction", m.max_heading_correction, m.max_heading_correction);
  pnh.param("motion/min_linear_speed", m.min_linear_speed, m.min_linear_speed);
  pnh.param("motion/min_angular_speed", m.min_angular_speed, m.min_angular_speed);
  pnh.param("motion/distance_tolerance", m.distance_tolerance, m.distance_tolerance);
  pnh.param("motion/angle_tolerance", m.angle_tolerance, m.angle_tolerance);
  pnh.param("motion/timeout_factor", m.timeout_factor, m.timeout_factor);
  pnh.param("motion/timeout_margin", m.timeout_margin, m.timeout_margin);
  pnh.param("motion/max_distance", m.max_distance, m.max_distance);
  pnh.param("motion/max_angle", m.max_angle, m.max_angle);
  pnh.param("motion/max_overshoot_distance", m.max_overshoot_distance, m.max_overshoot_distance);
  pnh.param("motion/max_overshoot_angle", m.max_overshoot_angle, m.max_overshoot_angle);

  pnh.param("link/timeout", link_timeout_, link_timeout_);
  pnh.param("link/reconnect_timeout", reconnect_timeout_, reconnect_timeout_);
  pnh.param("link/retry_period", retry_period_, retry_period_);
  pnh.param("covariance/pose_xy", covariances_.pose_xy, covariances_.pose_xy);
  pnh.param("covariance/pose_yaw", covariances_.pose_yaw, covariances_.pose_yaw);
  pnh.param("covariance/twist_linear", covariances_.twist_linear, covariances_.twist_linear);
  pnh.param("covariance/twist_angular", covariances_.twist_angular, covariances_.twist_angular);
  pnh.param("battery/full_voltage", battery_.full, battery_.full);
  pnh.param("battery/low_voltage", battery_.low, battery_.low);
  pnh.param("battery/dangerous_voltage", battery_.dangerous, battery_.dangerous);

  // Limits are never replaced by guesses: an invalid one (negative, zero, non-finite, beyond the base)
  // makes the driver refuse to drive (every command a stop; cmd_vel and goals refused with the reason,
  // diagnostics "Parameters" ERROR). Odometry, sensors and diagnostics keep working.
  const std::string limit_problems = validate(driver_config_);
  if (!limit_problems.empty())
    NODELET_ERROR("parameters refused, the base will be held still until they are fixed and the bridge restarted: "
                  "%s", limit_problems.c_str());
  if (m.max_angular_speed > kMaxReliableAngularSpeed)
    NODELET_WARN("motion/max_angular_speed %.2f rad/s exceeds what the gyro measures reliably (%.2f rad/s)",
                 m.max_angular_speed, kMaxReliableAngularSpeed);
  if (driver_config_.max_angular_speed > kMaxReliableAngularSpeed)
    NODELET_WARN("cmd_vel/max_angular_speed %.2f rad/s exceeds what the gyro measures reliably (%.2f rad/s)",
                 driver_config_.max_angular_speed, kMaxReliableAngularSpeed);
  if (!(link_timeout_ > 0.0) || !(reconnect_timeout_ > link_timeout_) || !(retry_period_ > 0.0))
  {
    NODELET_WARN("link/timeout (%.2f s) must be > 0 and < link/reconnect_timeout (%.2f s), retry_period (%.2f s) > 0; "
                 "using 0.1, 1.0, 0.5 s",
                 link_timeout_, reconnect_timeout_, retry_period_);
    link_timeout_ = 0.1;
    reconnect_timeout_ = 1.0;
    retry_period_ = 0.5;
  }
  if (!(battery_.full > battery_.low && battery_.low > battery_.dangerous))
  {
    NODELET_WARN("battery voltages must satisfy full > low > dangerous; using 16.5, 14.0, 13.2 V");
    battery_ = convert::BatteryThresholds();
  }
}

void KobukiBridgeNodelet::onInit()
{
  loadParameters();
  driver_ = std::make_unique<KobukiDriver>(driver_config_);
  ros::NodeHandle& nh = getNodeHandle();

  odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
  if (publish_encoder_odom_)
    encoder_odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom_encoder", 10);
  imu_pub_ = nh.advertise<sensor_msgs::Imu>("imu/data", 10);
  imu_raw_pub_ = nh.advertise<sensor_msgs::Imu>("imu/data_raw", 10);
  sensors_pub_ = nh.advertise<SensorState>("sensors/state", 10);
  battery_pub_ = nh.advertise<sensor_msgs::BatteryState>("sensors/battery", 1, true);
  cmd_vel_sub_ = nh.subscribe("cmd_vel", 1, &KobukiBridgeNodelet::cmdVelCallback, this);
  if (publish_tf_)
    tf_broadcaster_ = std::make_unique<tf2_ros::TransformBroadcaster>();

  action_server_ = std::make_unique<Server>(
      nh, "motion", [this](GoalHandle goal) { goalCallback(goal); }, [this](GoalHandle goal) { cancelCallback(goal); },
      false);
  action_server_->start();

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh, getPrivateNodeHandle(), getName());
  updater_->setHardwareID("Kobuki on " + port_);
  updater_->add("Link", this, &KobukiBridgeNodelet::diagnoseLink);
  updater_->add("Battery", this, &KobukiBridgeNodelet::diagnoseBattery);
  updater_->add("Watchdog", this, &KobukiBridgeNodelet::diagnoseWatchdog);
  updater_->add("Firmware", this, &KobukiBridgeNodelet::diagnoseFirmware);
  updater_->add("Safety", this, &KobukiBridgeNodelet::diagnoseSafety);
  updater_->add("Motion", this, &KobukiBridgeNodelet::diagnoseMotion);
  updater_->add("Parameters", this, &KobukiBridgeNodelet::diagnoseParameters);
  diagnostics_timer_ = nh.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { updater_->update(); });

  const auto& m = driver_config_.motion;
  NODELET_INFO("Kobuki bridge: port %s (115200 8N1 raw); publishes %s%s, %s, %s, %s, %s%s; subscribes %s; action %s",
               port_.c_str(), odom_pub_.getTopic().c_str(),
               publish_encoder_odom_ ? (" + " + encoder_odom_pub_.getTopic()).c_str() : "", imu_pub_.getTopic().c_str(),
               imu_raw_pub_.getTopic().c_str(), sensors_pub_.getTopic().c_str(), battery_pub_.getTopic().c_str(),
               publish_tf_ ? (", TF " + odom_frame_ + " -> " + base_frame_).c_str() : "",
               cmd_vel_sub_.getTopic().c_str(), nh.resolveName("motion").c_str());
  NODELET_INFO("Kobuki bridge: heading from %s; cmd_vel timeout %.2f s, limits %.2f m/s %.2f rad/s; motion limits "
               "%.2f m/s %.2f rad/s, ramps %.2f m/s^2 %.2f rad/s^2; link alive %.2f s, reconnect after %.2f s, "
               "retry every %.2f s",
               driver_config_.odometry.heading_source == HeadingSource::Gyro ? "gyro" : "encoders",
               driver_config_.cmd_vel_timeout, driver_config_.max_linear_speed, driver_config_.max_angular_speed,
               m.max_linear_speed, m.max_angular_speed, m.linear_acceleration, m.angular_acceleration, link_timeout_,
               reconnect_timeout_, retry_period_);

  installStopOnSigterm();
  io_thread_ = std::thread(&KobukiBridgeNodelet::ioLoop, this);
}

bool KobukiBridgeNodelet::waitFor(double seconds)
{
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return stopping_.load(); });
  return !stopping_;
}

void KobukiBridgeNodelet::ioLoop()
{
  std::vector<uint8_t> payload;
  uint8_t buffer[256];
  SteadyClock::time_point opened_at;
  while (!stopping_)
  {
    if (!serial_.isOpen())
    {
      std::string error;
      if (!serial_.open(port_, kBaudRate, error))
      {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          link_error_ = error;
        }
        NODELET_WARN_THROTTLE(5.0, "Kobuki not available: %s; retrying every %.1f s", error.c_str(), retry_period_);
        waitFor(retry_period_);
        continue;
      }
      finder_.reset();
      opened_at = SteadyClock::now();
      g_stop_fd = serial_.fileDescriptor();
      // Whatever the base last received (from us before a crash, or another program) stops now.
      writeStop("after opening the port");
      {
        std::lock_guard<std::mutex> lock(mutex_);
        driver_->connected(steadySeconds());
        port_open_ = true;
        link_error_.clear();
        connected_at_ = opened_at;
        versions_logged_ = false;
      }
      NODELET_INFO("opened %s; waiting for feedback", port_.c_str());
    }

    std::size_t received = 0;
    std::string error;
    const SerialPort::ReadStatus status = serial_.read(buffer, sizeof(buffer), received, 20, error);
    if (status == SerialPort::ReadStatus::Disconnected)
    {
      handleDisconnect(error);
      continue;
    }
    if (status == SerialPort::ReadStatus::Data)
    {
      finder_.push(buffer, received);
      while (serial_.isOpen() && finder_.next(payload))
        handlePayload(payload);
    }
    if (!serial_.isOpen())
      continue;
    std::optional<SteadyClock::time_point> last_valid;
    std::optional<MotionOutcome> stale_outcome;
    std::optional<GoalHandle> stale_goal;
    std::vector<uint8_t> stale_stop;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      finder_stats_ = finder_.statistics();
      last_valid = last_valid_packet_;
      // Feedback stopped or carries no fresh sensors: abort a motion and stop the base now, not only
      // when (if ever) the next packet comes.
      const double now = steadySeconds();
      stale_outcome = driver_->checkTimeouts(now);
      if (stale_outcome)
      {
        stale_goal = active_goal_;
        active_goal_.reset();
        last_motion_result_ = stale_outcome->message;
      }
      const Twist2D& sent = driver_->lastCommand();
      if (driver_->sensorsStale(now) && (sent.linear != 0.0 || sent.angular != 0.0))
        stale_stop = driver_->commandPacket(now);  // a stop: stale data holds the base
    }
    if (stale_outcome)
      finishGoal(stale_goal, *stale_outcome);
    if (!stale_stop.empty())
    {
      NODELET_WARN_THROTTLE(2.0, "no fresh sensor data for %.2f s: stopping the base", driver_config_.sensor_timeout);
      std::string error;
      if (!serial_.write(stale_stop.data(), stale_stop.size(), 20, error))
      {
        handleDisconnect("write failed: " + error);
        continue;
      }
    }
    const SteadyClock::time_point reference = last_valid && *last_valid > opened_at ? *last_valid : opened_at;
    const double silence = std::chrono::duration<double>(SteadyClock::now() - reference).count();
    if (silence > reconnect_timeout_)
      handleDisconnect("no valid packet for " + std::to_string(silence).substr(0, 4) + " s");
  }
}

void KobukiBridgeNodelet::handleDisconnect(const std::string& reason)
{
  // The link may be half dead (no valid packets in, or a failed write): try a stop before letting go,
  // because the firmware keeps driving at the last command it understood.
  writeStop("before closing the port");
  closePort();
  finder_.reset();
  std::optional<MotionOutcome> outcome;
  std::optional<GoalHandle> goal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    port_open_ = false;
    link_error_ = reason;
    ++reconnects_;
    outcome = driver_->disconnected(reason);
    if (outcome)
    {
      goal = active_goal_;
      active_goal_.reset();
      last_motion_result_ = outcome->message;
    }
  }
  NODELET_WARN("lost the Kobuki on %s (%s); reconnecting", port_.c_str(), reason.c_str());
  if (outcome)
    finishGoal(goal, *outcome);
}

void KobukiBridgeNodelet::handlePayload(const std::vector<uint8_t>& payload)
{
  protocol::Feedback feedback;
  if (!protocol::parseFeedback(payload.data(), payload.size(), feedback))
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++bad_payloads_;
    NODELET_WARN_THROTTLE(5.0, "dropped a feedback packet whose sub-payloads do not add up (%lu so far)",
                          static_cast<unsigned long>(bad_payloads_));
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
  std::vector<uint8_t> command;
  Hazards hazards, previous_hazards;
  bool watchdog_tripped = false;
  FirmwareState firmware = FirmwareState::Unknown;
  bool log_versions = false;
  std::string hardware, firmware_text, uid;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    now = steadySeconds();
    last_valid_packet_ = SteadyClock::now();
    outcome = driver_->handleFeedback(feedback, now);
    if (outcome)
    {
      goal = active_goal_;
      active_goal_.reset();
      last_motion_result_ = outcome->message;
    }
    else if (driver_->motionRunning() && active_goal_)
    {
      goal = active_goal_;
      remaining = driver_->motionRemaining();
    }
    command = driver_->commandPacket(now);
    hazards = driver_->hazards();
    previous_hazards = last_hazards_;
    last_hazards_ = hazards;
    watchdog_tripped = driver_->watchdogTrips() != last_watchdog_trips_;
    last_watchdog_trips_ = driver_->watchdogTrips();
    firmware = driver_->firmwareState();
    firmware_text = driver_->firmwareVersion() ? driver_->firmwareVersion()->toString() : "?";
    if (firmware != FirmwareState::Unknown && !versions_logged_)
    {
      versions_logged_ = log_versions = true;
      hardware = driver_->hardwareVersion() ? driver_->hardwareVersion()->toString() : "?";
      uid = driver_->uniqueId() ? driver_->uniqueId()->toString() : "?";
    }
    if (feedback.basic_sensors)
    {
      battery_voltage_ = feedback.basic_sensors->battery * protocol::kBatteryVoltageUnit;
      charger_ = feedback.basic_sensors->charger;
    }
  }

  std::string error;
  if (g_terminating)
    command = KobukiDriver::stopPacket();
  if (!serial_.write(command.data(), command.size(), 20, error))
  {
    handleDisconnect("write failed: " + error);
    return;
  }

  if (log_versions)
  {
    if (firmware == FirmwareState::Accepted)
      NODELET_INFO("Kobuki hardware %s, firmware %s, id %s", hardware.c_str(), firmware_text.c_str(), uid.c_str());
    else
      NODELET_ERROR("Kobuki firmware %s is not supported: this bridge speaks firmware major version 1 (e.g. 1.1.4, "
                    "1.2.0). The base will not be driven and its odometry is not published. (hardware %s, id %s)",
                    firmware_text.c_str(), hardware.c_str(), uid.c_str());
  }
  if (firmware == FirmwareState::Unknown &&
      std::chrono::duration<double>(SteadyClock::now() - connected_at_).count() > 2.0)
    NODELET_WARN_THROTTLE(5.0, "the base streams feedback but has not reported its firmware version; it is held "
                               "still until it does");
  if (firmware == FirmwareState::Refused)
  {
    NODELET_ERROR_THROTTLE(10.0, "Kobuki firmware %s refused (major version must be 1); not driving",
                           firmware_text.c_str());
    if (outcome)
      finishGoal(goal, *outcome);
    return;
  }
  if (!(hazards == previous_hazards))
  {
    if (hazards.any())
      NODELET_WARN("stopping the base: %s; motion into it is refused until it clears", hazards.describe().c_str());
    else
      NODELET_INFO("hazard cleared; motion allowed again");
  }
  if (watchdog_tripped)
    NODELET_WARN("no cmd_vel for %.2f s: stopping the base", driver_config_.cmd_vel_timeout);

  publishFeedback(feedback, stamp);

  if (outcome)
    finishGoal(goal, *outcome);
  else if (goal && remaining && goal->getGoalStatus().status == actionlib_msgs::GoalStatus::ACTIVE)
  {
    MotionFeedback fb;
    fb.remaining = *remaining;
    goal->publishFeedback(fb);
  }
}

void KobukiBridgeNodelet::publishFeedback(const protocol::Feedback& feedback, const ros::Time& stamp)
{
  Pose2D pose, encoder_pose;
  Twist2D twist, encoder_twist;
  std::optional<double> heading;
  double yaw_rate = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pose = driver_->odometry().pose();
    twist = driver_->odometry().twist();
    encoder_pose = driver_->encoderOdometry().pose();
    encoder_twist = driver_->encoderOdometry().twist();
    heading = driver_->gyroHeading();
    yaw_rate = driver_->gyroRate();
  }
  if (!feedback.basic_sensors)
    return;
  odom_pub_.publish(convert::toOdometry(pose, twist, stamp, odom_frame_, base_frame_, covariances_));
  if (publish_encoder_odom_)
    encoder_odom_pub_.publish(
        convert::toOdometry(encoder_pose, encoder_twist, stamp, odom_frame_, base_frame_, covariances_));
  if (tf_broadcaster_)
    tf_broadcaster_->sendTransform(convert::toTransform(pose, stamp, odom_frame_, base_frame_));
  if (heading && feedback.inertial)
    imu_pub_.publish(convert::toImu(*heading, yaw_rate, feedback.raw_gyro ? &*feedback.raw_gyro : nullptr, stamp,
                                        imu_frame_, covariances_));
  if (feedback.raw_gyro && !feedback.raw_gyro->samples.empty())
    imu_raw_pub_.publish(convert::toRawImu(*feedback.raw_gyro, stamp, imu_frame_, covariances_.twist_angular));
  sensors_pub_.publish(convert::toSensorState(*feedback.basic_sensors,
                                                  feedback.cliff_adc ? &*feedback.cliff_adc : nullptr,
                                                  feedback.motor_current ? &*feedback.motor_current : nullptr, stamp));
  if (last_battery_publish_.isZero() || stamp < last_battery_publish_ || (stamp - last_battery_publish_).toSec() >= 1.0)
  {
    battery_pub_.publish(convert::toBatteryState(feedback.basic_sensors->battery * protocol::kBatteryVoltageUnit,
                                                     feedback.basic_sensors->charger, battery_, stamp));
    last_battery_publish_ = stamp;
  }
}

void KobukiBridgeNodelet::finishGoal(std::optional<GoalHandle> goal, const MotionOutcome& outcome)
{
  if (outcome.succeeded)
    NODELET_INFO("motion command done: %s (%.4f)", outcome.message.c_str(), outcome.progress);
  else
    NODELET_WARN("motion command aborted: %s", outcome.message.c_str());
  if (!goal)
    return;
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

void KobukiBridgeNodelet::cmdVelCallback(const geometry_msgs::Twist::ConstPtr& msg)
{
  std::string reason;
  bool accepted;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    accepted = driver_->setVelocity(convert::fromTwist(*msg), steadySeconds(), &reason);
  }
  if (!accepted)
    NODELET_WARN_THROTTLE(2.0, "cmd_vel ignored: %s", reason.c_str());
}

void KobukiBridgeNodelet::goalCallback(GoalHandle goal)
{
  const MotionGoalConstPtr request = goal.getGoal();
  std::optional<GoalHandle> preempted;
  std::optional<MotionOutcome> preempted_outcome;
  std::string error;
  bool started = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_goal_)
    {
      // A new goal replaces the running one.
      preempted = active_goal_;
      active_goal_.reset();
      preempted_outcome = driver_->cancelMotion("preempted by a new goal");
    }
    switch (request->command)
    {
      case MotionGoal::MOVE_STRAIGHT: started = driver_->startStraight(request->amount, error); break;
      case MotionGoal::ROTATE_CCW:
        started = driver_->startRotate(request->amount, RotationDirection::CounterClockwise, error);
        break;
      case MotionGoal::ROTATE_CW:
        started = driver_->startRotate(request->amount, RotationDirection::Clockwise, error);
        break;
      default: error = "unknown command " + std::to_string(request->command); break;
    }
    if (started)
      active_goal_ = goal;
  }
  if (preempted)
  {
    MotionResult result;
    result.message = "preempted by a new goal";
    result.achieved = preempted_outcome ? preempted_outcome->progress : 0.0;
    preempted->setCanceled(result, result.message);
  }
  if (started)
  {
    goal.setAccepted();
    NODELET_INFO("motion command %u accepted (amount %.4f)", request->command, request->amount);
  }
  else
  {
    MotionResult result;
    result.message = error;
    goal.setRejected(result, error);
    NODELET_WARN("motion command %u refused: %s", request->command, error.c_str());
  }
}

void KobukiBridgeNodelet::cancelCallback(GoalHandle goal)
{
  std::optional<MotionOutcome> outcome;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!active_goal_ || !(*active_goal_ == goal))
      return;
    active_goal_.reset();
    outcome = driver_->cancelMotion("cancelled");
  }
  MotionResult result;
  result.message = "cancelled";
  result.achieved = outcome ? outcome->progress : 0.0;
  goal.setCanceled(result, result.message);
}

void KobukiBridgeNodelet::diagnoseLink(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const double age = last_valid_packet_
                         ? std::chrono::duration<double>(SteadyClock::now() - *last_valid_packet_).count()
                         : -1.0;
  if (!port_open_)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "not connected: %s", link_error_.c_str());
  else if (age < 0.0 || age > link_timeout_)
    stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "port open but no valid packets");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "alive");
  stat.add("Port", port_);
  stat.add("Last valid packet age [s]", age);
  stat.add("Valid packets", finder_stats_.packets);
  stat.add("Checksum errors", finder_stats_.checksum_errors);
  stat.add("Malformed packets", finder_stats_.malformed_packets);
  stat.add("Discarded bytes", finder_stats_.discarded_bytes);
  stat.add("Unparseable payloads", bad_payloads_);
  stat.add("Reconnects", reconnects_);
  stat.add("Rejected odometry samples", driver_->odometry().rejectedSamples());
}

void KobukiBridgeNodelet::diagnoseBattery(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (battery_voltage_ < 0.0)
  {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no data");
    return;
  }
  if (battery_voltage_ < battery_.dangerous)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "dangerously low: %.1f V", battery_voltage_);
  else if (battery_voltage_ < battery_.low)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "low: %.1f V", battery_voltage_);
  else
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "%.1f V", battery_voltage_);
  stat.add("Voltage [V]", battery_voltage_);
  stat.add("Charger state", static_cast<int>(charger_));
}

void KobukiBridgeNodelet::diagnoseWatchdog(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const double now = steadySeconds();
  if (driver_->motionRunning())
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "motion command running");
  else if (driver_->watchdogTripped(now))
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "base stopped: no cmd_vel for more than %.2f s",
                  driver_config_.cmd_vel_timeout);
  else if (driver_->lastCommandSource() == CommandSource::Velocity)
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "cmd_vel arriving");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle");
  stat.add("Timeout [s]", driver_config_.cmd_vel_timeout);
  stat.add("Trips", driver_->watchdogTrips());
}

void KobukiBridgeNodelet::diagnoseFirmware(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string fw = driver_->firmwareVersion() ? driver_->firmwareVersion()->toString() : "unknown";
  const std::string hw = driver_->hardwareVersion() ? driver_->hardwareVersion()->toString() : "unknown";
  switch (driver_->firmwareState())
  {
    case FirmwareState::Accepted: stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "firmware %s", fw.c_str()); break;
    case FirmwareState::Refused:
      stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "unsupported firmware %s (major version must be 1)",
                    fw.c_str());
      break;
    case FirmwareState::Unknown: stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "firmware version not reported yet"); break;
  }
  stat.add("Firmware", fw);
  stat.add("Hardware", hw);
  stat.add("Unique id", driver_->uniqueId() ? driver_->uniqueId()->toString() : std::string("unknown"));
}

void KobukiBridgeNodelet::diagnoseSafety(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const Hazards& h = driver_->hazards();
  if (h.any())
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "base held: %s", h.describe().c_str());
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "clear");
  stat.add("Bumper", h.bumper);
  stat.add("Cliff", h.cliff);
  stat.add("Wheel drop", h.wheel_drop);
}

void KobukiBridgeNodelet::diagnoseMotion(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (driver_->motionRunning())
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "running, %.3f to go", driver_->motionRemaining());
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle");
  stat.add("Last result", last_motion_result_);
  stat.add("Block reason", driver_->blockReason());
}

void KobukiBridgeNodelet::diagnoseParameters(diagnostic_updater::DiagnosticStatusWrapper& stat)
{
  std::lock_guard<std::mutex> lock(mutex_);
  if (driver_->configError().empty())
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "limits valid");
  else
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "parameters refused, base held still: %s",
                  driver_->configError().c_str());
}
}  // namespace kobuki_bridge

PLUGINLIB_EXPORT_CLASS(kobuki_bridge::KobukiBridgeNodelet, nodelet::Nodelet)
