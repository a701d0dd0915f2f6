// kobuki_sim: a simulated Kobuki behind a pseudo-terminal in raw mode. It streams the real
// protocol at 50 Hz (optionally faster than real time, publishing /clock), answers version and id
// requests, publishes its true pose for tests, injects faults, and fakes unplugging by closing the
// pseudo-terminal and removing the device symlink for a while. On sim/mute (std_msgs/Bool) it stops streaming
// feedback but keeps obeying commands (a stuck firmware or a broken TX line).
// With ~script (a text file of "t x y theta" [s m m rad] lines, the base relative to its start) the base follows
// that trajectory instead of the commands, t counted from the ROS time received on ~script_origin_topic
// (std_msgs/Time; until then it holds the first pose): a test drives it along the same motion a rendered camera
// sequence shows, and the encoders and the gyro measure it with their errors (test/sim/).
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <ros/ros.h>
#include <nav_msgs/Odometry.h>
#include <rosgraph_msgs/Clock.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Time.h>
#include <tf2/LinearMath/Quaternion.h>

#include "kobuki_bridge/SetHazards.h"
#include "kobuki_bridge/Unplug.h"
#include "kobuki_bridge/sim/simulated_base.h"

namespace kobuki_bridge {
namespace sim {
/// Master side of a pseudo-terminal whose slave is reachable through a symlink.
class PseudoTerminal {
 public:
  ~PseudoTerminal() { close(); }

  /// Creates the pty, puts its slave in raw mode and points link at it.
  bool open(const std::string& link, std::string& error) {
    close();
    const int master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
      error = std::string("cannot create a pseudo-terminal: ") + std::strerror(errno);
      if (master >= 0) ::close(master);
      return false;
    }
    const char* name = ptsname(master);
    if (!name) {
      error = "ptsname failed";
      ::close(master);
      return false;
    }
    slave_ = name;
    // Raw mode before anyone connects: a cooked slave would echo our feedback back to us.
    const int slave = ::open(slave_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (slave >= 0) {
      termios tio{};
      if (tcgetattr(slave, &tio) == 0) {
        cfmakeraw(&tio);
        cfsetispeed(&tio, B115200);
        cfsetospeed(&tio, B115200);
        tcsetattr(slave, TCSANOW, &tio);
      }
      ::close(slave);
    }
    if (!replaceLink(link, error)) {
      ::close(master);
      return false;
    }
    master_ = master;
    link_ = link;
    return true;
  }

  /// Closes the master (the slave side sees a hang-up) and removes the symlink.
  void close() {
    if (master_ >= 0) {
      ::close(master_);
      master_ = -1;
    }
    if (!link_.empty()) {
      removeLink(link_);
      link_.clear();
    }
  }

  bool isOpen() const { return master_ >= 0; }
  int fd() const { return master_; }
  const std::string& slave() const { return slave_; }

  /// Removes path only if it is a symlink (never a real file or device).
  static bool removeLink(const std::string& path) {
    struct stat st {};
    if (lstat(path.c_str(), &st) != 0) return true;
    if (!S_ISLNK(st.st_mode)) return false;
    return unlink(path.c_str()) == 0;
  }

 private:
  bool replaceLink(const std::string& link, std::string& error) {
    if (!removeLink(link)) {
      error = link + " exists and is not a symlink; refusing to replace it";
      return false;
    }
    if (symlink(slave_.c_str(), link.c_str()) != 0) {
      error = "cannot create symlink " + link + ": " + std::strerror(errno);
      return false;
    }
    return true;
  }

  int master_ = -1;
  std::string slave_;
  std::string link_;
};

class KobukiSimNode {
 public:
  KobukiSimNode() : pnh_("~") {
    SimConfig c;
    pnh_.param("device", device_, std::string("/tmp/kobuki_sim"));
    pnh_.param("rate", rate_, 50.0);
    pnh_.param("time_scale", time_scale_, 1.0);
    pnh_.param("publish_clock", publish_clock_, false);
    pnh_.param("unplug_period", unplug_period_, 0.0);
    pnh_.param("unplug_duration", unplug_duration_, 2.0);
    pnh_.param("wheel_slip", c.wheel_slip, c.wheel_slip);
    pnh_.param("rotation_slip", c.rotation_slip, c.rotation_slip);
    pnh_.param("slip_noise", c.slip_noise, c.slip_noise);
    pnh_.param("gyro_bias", c.gyro_bias, c.gyro_bias);
    pnh_.param("gyro_scale_error", c.gyro_scale_error, c.gyro_scale_error);
    pnh_.param("gyro_noise", c.gyro_noise, c.gyro_noise);
    pnh_.param("motor_time_constant", c.motor_time_constant, c.motor_time_constant);
    pnh_.param("battery_voltage", c.battery_voltage, c.battery_voltage);
    int seed = static_cast<int>(c.seed);
    pnh_.param("seed", seed, seed);
    c.seed = static_cast<uint32_t>(seed);
    pnh_.param("raw_gyro_samples", c.raw_gyro_samples, c.raw_gyro_samples);
    pnh_.param("shuffle_subpayloads", c.shuffle_subpayloads, c.shuffle_subpayloads);
    pnh_.param("unknown_subpayload", c.unknown_subpayload, c.unknown_subpayload);
    pnh_.param("faults/corrupt_probability", c.corrupt_probability, c.corrupt_probability);
    pnh_.param("faults/truncate_probability", c.truncate_probability, c.truncate_probability);
    pnh_.param("faults/garbage_probability", c.garbage_probability, c.garbage_probability);
    std::string firmware, hardware;
    pnh_.param("firmware_version", firmware, std::string("1.2.0"));
    pnh_.param("hardware_version", hardware, std::string("1.0.4"));
    parseVersion(firmware, c.firmware_version);
    parseVersion(hardware, c.hardware_version);
    if (!(rate_ > 0.0) || !(time_scale_ > 0.0)) {
      ROS_WARN("kobuki_sim: rate and time_scale must be > 0; using 50 Hz, 1x");
      rate_ = 50.0;
      time_scale_ = 1.0;
    }
    base_ = std::make_unique<SimulatedBase>(c);
    std::string script_origin_topic;
    pnh_.param("script", script_file_, std::string(""));
    pnh_.param("script_origin_topic", script_origin_topic, std::string("sim/script_origin"));
    if (!script_file_.empty()) {
      std::string error;
      if (!loadScript(script_file_, error)) {
        ROS_ERROR("kobuki_sim: script %s: %s; following the commands instead", script_file_.c_str(), error.c_str());
        script_.clear();
      } else {
        if (time_scale_ != 1.0)
          ROS_WARN("kobuki_sim: a script runs on ROS time; time_scale %.2f is ignored for its motion", time_scale_);
        script_origin_sub_ = nh_.subscribe(script_origin_topic, 1, &KobukiSimNode::onScriptOrigin, this);
        ROS_INFO("kobuki_sim: following %s (%zu poses, %.1f s) from the time on %s", script_file_.c_str(),
                 script_.size(), script_.back().t, script_origin_sub_.getTopic().c_str());
      }
    }

    true_pose_pub_ = nh_.advertise<nav_msgs::Odometry>("sim/true_pose", 10);
    connected_pub_ = nh_.advertise<std_msgs::Bool>("sim/connected", 1, true);
    if (publish_clock_) clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
    unplug_srv_ = nh_.advertiseService("sim/unplug", &KobukiSimNode::onUnplug, this);
    hazards_srv_ = nh_.advertiseService("sim/set_hazards", &KobukiSimNode::onSetHazards, this);
    // A mute base still reads and obeys commands but streams no feedback (a stuck firmware, a broken
    // TX line): only the host's stale-data stop can then stop it.
    mute_sub_ = nh_.subscribe<std_msgs::Bool>("sim/mute", 1, [this](const std_msgs::Bool::ConstPtr& msg) {
      if (mute_.exchange(msg->data) != msg->data)
        ROS_INFO("kobuki_sim: feedback %s", msg->data ? "muted (commands still obeyed)" : "streaming again");
    });
    ROS_INFO(
        "kobuki_sim: device %s, %.0f Hz, time x%.1f%s, firmware %s, slip %.4f/%.4f, gyro bias %.2e rad/s, "
        "faults corrupt %.2f truncate %.2f garbage %.2f, unplug every %.1f s",
        device_.c_str(), rate_, time_scale_, publish_clock_ ? " (publishing /clock)" : "",
        c.firmware_version.toString().c_str(), c.wheel_slip, c.rotation_slip, c.gyro_bias, c.corrupt_probability,
        c.truncate_probability, c.garbage_probability, unplug_period_);
  }

  ~KobukiSimNode() { pty_.close(); }

  void run() {
    const double dt = 1.0 / rate_;  // simulated step [s]
    const auto wall_period = std::chrono::duration<double>(dt / time_scale_);
    start_ = ros::WallTime::now();
    plug();
    auto next = std::chrono::steady_clock::now();
    while (ros::ok()) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(wall_period);
      const auto now = std::chrono::steady_clock::now();
      if (next < now - 5 * wall_period) next = now;  // fell far behind (machine busy): do not burst
      std::this_thread::sleep_until(next);
      step(dt);
    }
  }

 private:
  static void parseVersion(const std::string& text, protocol::Version& v) {
    unsigned major = 0, minor = 0, patch = 0;
    if (std::sscanf(text.c_str(), "%u.%u.%u", &major, &minor, &patch) == 3) {
      v.major = static_cast<uint8_t>(major);
      v.minor = static_cast<uint8_t>(minor);
      v.patch = static_cast<uint8_t>(patch);
    } else
      ROS_WARN("kobuki_sim: version '%s' is not major.minor.patch; keeping %s", text.c_str(), v.toString().c_str());
  }

  ros::Time simNow() const { return ros::Time(start_.toSec() + base_->time()); }

  void plug() {
    std::string error;
    if (!pty_.open(device_, error)) {
      ROS_ERROR_THROTTLE(5.0, "kobuki_sim: %s", error.c_str());
      return;
    }
    ROS_INFO("kobuki_sim: %s -> %s", device_.c_str(), pty_.slave().c_str());
    std_msgs::Bool msg;
    msg.data = true;
    connected_pub_.publish(msg);
  }

  void unplug() {
    pty_.close();
    ROS_INFO("kobuki_sim: unplugged %s", device_.c_str());
    std_msgs::Bool msg;
    msg.data = false;
    connected_pub_.publish(msg);
  }

  void step(double dt) {
    std::lock_guard<std::mutex> lock(mutex_);
    const double t = base_->time();
    if (unplug_period_ > 0.0 && t >= next_auto_unplug_) {
      if (next_auto_unplug_ > 0.0) unplug_until_ = t + unplug_duration_;
      next_auto_unplug_ = t + unplug_period_;
    }
    if (pty_.isOpen() && t < unplug_until_)
      unplug();
    else if (!pty_.isOpen() && t >= unplug_until_)
      plug();

    if (pty_.isOpen()) {
      uint8_t buffer[512];
      for (;;) {
        const ssize_t n = ::read(pty_.fd(), buffer, sizeof(buffer));
        if (n <= 0) break;  // EAGAIN, or EIO while no one has the slave open
        base_->receive(buffer, static_cast<std::size_t>(n));
      }
    }
    const std::vector<uint8_t> packet = script_.empty() ? base_->step(dt) : base_->stepTo(scriptPose(), dt);
    if (pty_.isOpen() && !mute_) {
      const ssize_t n = ::write(pty_.fd(), packet.data(), packet.size());
      if (n < static_cast<ssize_t>(packet.size()))
        ++dropped_writes_;  // nobody reads and the pty buffer is full: the bytes are lost
    }

    const ros::Time stamp = simNow();
    if (publish_clock_) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    nav_msgs::OdometryPtr odom(new nav_msgs::Odometry);
    odom->header.stamp = stamp;
    odom->header.frame_id = "sim_world";
    odom->child_frame_id = "sim_base";
    const Pose2D& p = base_->truePose();
    odom->pose.pose.position.x = p.x;
    odom->pose.pose.position.y = p.y;
    tf2::Quaternion q;
    q.setRPY(0.0, 0.0, p.theta);
    odom->pose.pose.orientation.x = q.x();
    odom->pose.pose.orientation.y = q.y();
    odom->pose.pose.orientation.z = q.z();
    odom->pose.pose.orientation.w = q.w();
    odom->twist.twist.linear.x = base_->trueTwist().linear;
    odom->twist.twist.angular.z = base_->trueTwist().angular;
    true_pose_pub_.publish(odom);
  }

  struct ScriptPose {
    double t, x, y, theta;
  };

  bool loadScript(const std::string& path, std::string& error) {
    std::ifstream in(path);
    if (!in) {
      error = "cannot open";
      return false;
    }
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      ScriptPose p{};
      if (!(fields >> p.t >> p.x >> p.y >> p.theta) || !std::isfinite(p.t) || !std::isfinite(p.x) ||
          !std::isfinite(p.y) || !std::isfinite(p.theta) || (!script_.empty() && p.t <= script_.back().t)) {
        error = "line " + std::to_string(number) + " is not \"t x y theta\" with t increasing";
        return false;
      }
      script_.push_back(p);
    }
    if (script_.empty()) {
      error = "no poses";
      return false;
    }
    return true;
  }

  void onScriptOrigin(const std_msgs::Time& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!script_started_ || msg.data.toSec() != script_origin_)
      ROS_INFO("kobuki_sim: script time 0 at %.3f", msg.data.toSec());
    script_origin_ = msg.data.toSec();
    script_started_ = true;
  }

  /// The script's pose now (linear interpolation; the first pose before the origin is known, the last after the end).
  Pose2D scriptPose() const {
    const double t = script_started_ ? ros::Time::now().toSec() - script_origin_ : script_.front().t;
    auto after = std::lower_bound(script_.begin(), script_.end(), t,
                                  [](const ScriptPose& p, double time) { return p.t < time; });
    ScriptPose p = after == script_.end() ? script_.back() : *after;
    if (after != script_.begin() && after != script_.end()) {
      const ScriptPose& a = *(after - 1);
      const double w = (t - a.t) / (p.t - a.t);
      p.x = a.x + w * (p.x - a.x);
      p.y = a.y + w * (p.y - a.y);
      p.theta = a.theta + w * (p.theta - a.theta);
    }
    Pose2D pose;
    pose.x = p.x;
    pose.y = p.y;
    pose.theta = normalizeAngle(p.theta);
    return pose;
  }

  bool onUnplug(Unplug::Request& req, Unplug::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!(req.duration >= 0.0)) {
      res.success = false;
      res.message = "duration must be >= 0";
      return true;
    }
    unplug_until_ = base_->time() + req.duration;
    res.success = true;
    res.message = "unplugged for " + std::to_string(req.duration) + " s";
    return true;
  }

  bool onSetHazards(SetHazards::Request& req, SetHazards::Response& res) {
    std::lock_guard<std::mutex> lock(mutex_);
    base_->setHazards(req.bumper, req.cliff, req.wheel_drop);
    res.success = true;
    return true;
  }

  ros::NodeHandle nh_, pnh_;
  std::unique_ptr<SimulatedBase> base_;
  PseudoTerminal pty_;
  std::mutex mutex_;
  std::string device_;
  double rate_ = 50.0, time_scale_ = 1.0;
  bool publish_clock_ = false;
  double unplug_period_ = 0.0, unplug_duration_ = 2.0;
  double unplug_until_ = -1.0, next_auto_unplug_ = 0.0;
  uint64_t dropped_writes_ = 0;
  ros::WallTime start_;
  ros::Publisher true_pose_pub_, connected_pub_, clock_pub_;
  ros::ServiceServer unplug_srv_, hazards_srv_;
  std::string script_file_;
  std::vector<ScriptPose> script_;  ///< empty: follow the commands
  ros::Subscriber script_origin_sub_;
  ros::Subscriber mute_sub_;
  std::atomic<bool> mute_{false};  ///< sim/mute: no feedback written
  bool script_started_ = false;
  double script_origin_ = 0.0;  ///< [s] ROS time of script time 0
};
}  // namespace sim
}  // namespace kobuki_bridge

int main(int argc, char** argv) {
  ros::init(argc, argv, "kobuki_sim");
  kobuki_bridge::sim::KobukiSimNode node;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  node.run();
  return 0;
}
