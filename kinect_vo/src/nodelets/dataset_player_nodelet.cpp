// kinect_vo/DatasetPlayer: a TUM-format directory (associations.txt, rgb/, depth/, dataset.yaml) published as
// camera topics at a chosen rate, as a simulated Kinect: camera/rgb/image_raw, camera/depth_registered/image_raw
// (16UC1 [mm] or 32FC1 [m]), camera/rgb/camera_info; odometry.txt (t x y theta of the base per line), when the
// directory has one, as nav_msgs/Odometry on base_odom. Loops keep time running forward.
//
// Lock-step (lockstep: true): the next frame goes out only when vo/status of the last one arrived and, for a
// tracked frame with a map that acknowledges frames (lockstep_map_topic), when the map took it; a frame that is
// not through in lockstep_timeout is reported and playback moves on. With 32FC1 depth the graph then sees
// exactly the frames kinect_vo_offline --sequential reads (test/rostest/lockstep_equality_map.test).

#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <memory>
#include <thread>

#include <boost/make_shared.hpp>
#include <kinect_vo_msgs/VoStatus.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Header.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include "kinect_vo/lockstep_gate.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/tum_dataset.h"

namespace kinect_vo {

class DatasetPlayerNodelet : public nodelet::Nodelet {
 public:
  ~DatasetPlayerNodelet() override;

 private:
  void onInit() override;
  void run();
  void play();
  bool sleepUntil(const ros::WallTime& when);
  bool waitForGraph();
  bool publishFrame(const RgbdFrame& frame, const ros::Time& stamp);
  void publishOdometry(const BaseOdometry& o, const ros::Time& stamp);

  // Parameters.
  std::string dataset_dir_, stamp_mode_ = "dataset", frame_id_ = "camera_rgb_optical_frame";
  std::string colour_encoding_ = "bgr8", depth_encoding_ = "16UC1";
  std::string odom_frame_ = "odom", odom_child_frame_ = "base_footprint";
  double rate_ = 30.0, stamp_offset_ = 0.0, start_delay_ = 0.0;
  int start_ = 0, end_ = -1, loop_count_ = 0;
  bool loop_ = false, publish_clock_ = false, shutdown_when_done_ = false, preload_ = false;
  bool wait_for_subscribers_ = true, odom_tf_ = false;
  bool lockstep_ = false;
  double lockstep_timeout_ = 10.0, lockstep_startup_timeout_ = 60.0, lockstep_mount_wait_ = 5.0;  // [s] wall
  std::string lockstep_map_topic_, lockstep_mount_frame_ = "base_footprint";
  std::vector<std::string> lockstep_ready_topics_{"vo/feature_frame"};

  ros::Publisher rgb_pub_, depth_pub_, info_pub_, odom_pub_, done_pub_, clock_pub_;
  ros::Subscriber status_sub_, map_sub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  StreamDiagnostics diagnostics_;
  LockstepGate gate_;
  std::vector<BaseOdometry> odometry_;
  std::atomic<bool> stop_{false};
  std::atomic<uint32_t> published_{0};
  std::thread worker_;
};

DatasetPlayerNodelet::~DatasetPlayerNodelet() {
  stop_ = true;
  gate_.stop();
  if (worker_.joinable()) worker_.join();
}

void DatasetPlayerNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.param("dataset", dataset_dir_, dataset_dir_);
  pnh.param("rate", rate_, rate_);
  pnh.param("start", start_, start_);
  pnh.param("end", end_, end_);
  pnh.param("loop", loop_, loop_);
  pnh.param("loop_count", loop_count_, loop_count_);
  pnh.param("stamps", stamp_mode_, stamp_mode_);
  pnh.param("stamp_offset", stamp_offset_, stamp_offset_);
  pnh.param("publish_clock", publish_clock_, publish_clock_);
  pnh.param("frame_id", frame_id_, frame_id_);
  pnh.param("colour_encoding", colour_encoding_, colour_encoding_);
  pnh.param("depth_encoding", depth_encoding_, depth_encoding_);
  pnh.param("preload", preload_, preload_);
  pnh.param("wait_for_subscribers", wait_for_subscribers_, wait_for_subscribers_);
  pnh.param("start_delay", start_delay_, start_delay_);
  pnh.param("shutdown_when_done", shutdown_when_done_, shutdown_when_done_);
  pnh.param("odometry/frame_id", odom_frame_, odom_frame_);
  pnh.param("odometry/child_frame_id", odom_child_frame_, odom_child_frame_);
  pnh.param("odometry/publish_tf", odom_tf_, odom_tf_);
  pnh.param("lockstep", lockstep_, lockstep_);
  pnh.param("lockstep_timeout", lockstep_timeout_, lockstep_timeout_);
  pnh.param("lockstep_startup_timeout", lockstep_startup_timeout_, lockstep_startup_timeout_);
  pnh.param("lockstep_map_topic", lockstep_map_topic_, lockstep_map_topic_);
  pnh.param("lockstep_mount_frame", lockstep_mount_frame_, lockstep_mount_frame_);
  pnh.param("lockstep_mount_wait", lockstep_mount_wait_, lockstep_mount_wait_);
  pnh.param("lockstep_ready_topics", lockstep_ready_topics_, lockstep_ready_topics_);
  frame_id_ = convert::normaliseFrameId(frame_id_);
  odom_frame_ = convert::normaliseFrameId(odom_frame_);
  odom_child_frame_ = convert::normaliseFrameId(odom_child_frame_);
  lockstep_mount_frame_ = convert::normaliseFrameId(lockstep_mount_frame_);
  if (!(rate_ > 0.0)) {
    NODELET_WARN("rate %.3f Hz is not positive: using 30 Hz", rate_);
    rate_ = 30.0;
  }
  if (stamp_mode_ != "dataset" && stamp_mode_ != "now") {
    NODELET_WARN("stamps '%s' is neither dataset nor now: using dataset", stamp_mode_.c_str());
    stamp_mode_ = "dataset";
  }
  if (colour_encoding_ != "bgr8" && colour_encoding_ != "rgb8") {
    NODELET_WARN("colour_encoding '%s' is neither bgr8 nor rgb8: using bgr8", colour_encoding_.c_str());
    colour_encoding_ = "bgr8";
  }
  if (depth_encoding_ != "16UC1" && depth_encoding_ != "32FC1") {
    NODELET_WARN("depth_encoding '%s' is neither 16UC1 nor 32FC1: using 16UC1", depth_encoding_.c_str());
    depth_encoding_ = "16UC1";
  }
  if (!(lockstep_timeout_ > 0.0)) {
    NODELET_WARN("lockstep_timeout %.3f s is not positive: using 10 s", lockstep_timeout_);
    lockstep_timeout_ = 10.0;
  }
  if (lockstep_ && depth_encoding_ == "16UC1")
    NODELET_WARN("lockstep with depth_encoding 16UC1 rounds depth to millimetres: the graph does not see the "
                 "dataset's depth (use 32FC1 to compare with kinect_vo_offline)");
  if (publish_clock_ && stamp_mode_ == "now")
    NODELET_WARN("publish_clock with stamps 'now' makes the clock follow itself: use stamps 'dataset'");
  if (loop_count_ > 0 && !loop_) NODELET_WARN("loop_count %d has no effect without loop: true", loop_count_);

  rgb_pub_ = nh.advertise<sensor_msgs::Image>("camera/rgb/image_raw", 2);
  depth_pub_ = nh.advertise<sensor_msgs::Image>("camera/depth_registered/image_raw", 2);
  info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("camera/rgb/camera_info", 2);
  odom_pub_ = nh.advertise<nav_msgs::Odometry>("base_odom", 10);
  done_pub_ = nh.advertise<std_msgs::Bool>("player/done", 1, true);
  if (publish_clock_) clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  if (odom_tf_) tf_broadcaster_.reset(new tf2_ros::TransformBroadcaster);
  if (lockstep_) {
    // Listening from the start: /tf_static is latched, and a listener added later in this process may never
    // see what the process already received.
    if (!lockstep_mount_frame_.empty()) tf_listener_.reset(new tf2_ros::TransformListener(tf_buffer_, nh));
    status_sub_ = nh.subscribe<kinect_vo_msgs::VoStatus>("vo/status", 10, [this](const kinect_vo_msgs::VoStatusConstPtr& s) {
      const bool tracked = s->state == kinect_vo_msgs::VoStatus::TRACKING ||
                           s->state == kinect_vo_msgs::VoStatus::STATIC || s->state == kinect_vo_msgs::VoStatus::RECOVERED;
      gate_.statusArrived(static_cast<int64_t>(s->header.stamp.toNSec()), tracked);
    });
    if (!lockstep_map_topic_.empty())
      map_sub_ = nh.subscribe<std_msgs::Header>(lockstep_map_topic_, 10, [this](const std_msgs::HeaderConstPtr& h) {
        gate_.mapTook(static_cast<int64_t>(h->stamp.toNSec()));
      });
  }
  std_msgs::Bool done;
  done.data = false;
  done_pub_.publish(done);
  diagnostics_.start(nh, pnh, getName(), rgb_pub_.getTopic(), 0.5 * rate_, 1.5 * rate_, 1.0);

  NODELET_INFO("plays %s at %.1f Hz (frames %d..%s, loop %s%s, stamps %s%s, %s + %s) on %s, %s, %s; odometry.txt "
               "on %s; done flag on %s",
               dataset_dir_.c_str(), rate_, start_, end_ < 0 ? "end" : std::to_string(end_).c_str(),
               loop_ ? "on" : "off", loop_ && loop_count_ > 0 ? (", " + std::to_string(loop_count_) + " passes").c_str() : "",
               stamp_mode_.c_str(), publish_clock_ ? ", publishing /clock" : "", colour_encoding_.c_str(),
               depth_encoding_.c_str(), rgb_pub_.getTopic().c_str(), depth_pub_.getTopic().c_str(),
               info_pub_.getTopic().c_str(), odom_pub_.getTopic().c_str(), done_pub_.getTopic().c_str());
  if (lockstep_)
    NODELET_INFO("lock-step: the next frame after %s%s%s (timeout %.1f s)", status_sub_.getTopic().c_str(),
                 map_sub_ ? " and, for tracked frames, " : "", map_sub_ ? map_sub_.getTopic().c_str() : "",
                 lockstep_timeout_);
  worker_ = std::thread(&DatasetPlayerNodelet::run, this);
}

namespace {

// ros::Time(double) throws outside 0 .. 2^32 s (a negative stamp_offset, very many loops): the frame is
// skipped with a reason instead.
bool toRosTime(double seconds, ros::Time& out) {
  if (!(seconds >= 0.0 && seconds < 4294967295.0)) return false;
  out = ros::Time(seconds);
  return true;
}

// True when the master lists a subscriber of `topic` (resolved) other than `except_node` (empty: any).
bool masterListsSubscriber(const std::string& topic, const std::string& except_node) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return false;
  if (payload.getType() != XmlRpc::XmlRpcValue::TypeArray || payload.size() < 2) return false;
  XmlRpc::XmlRpcValue& subscribers = payload[1];  // [[topic, [node, ...]], ...]
  for (int i = 0; i < subscribers.size(); ++i) {
    if (static_cast<std::string>(subscribers[i][0]) != topic) continue;
    for (int n = 0; n < subscribers[i][1].size(); ++n)
      if (static_cast<std::string>(subscribers[i][1][n]) != except_node) return true;
  }
  return false;
}

}  // namespace

bool DatasetPlayerNodelet::sleepUntil(const ros::WallTime& when) {
  // Short sleeps, so unloading the nodelet never waits long.
  while (!stop_ && ros::ok()) {
    const ros::WallDuration left = when - ros::WallTime::now();
    if (left <= ros::WallDuration(0)) return true;
    std::min(left, ros::WallDuration(0.05)).sleep();
  }
  return false;
}

bool DatasetPlayerNodelet::waitForGraph() {
  // A first frame sent while a nodelet is still loading would be lost, one sent before the estimator knows the
  // camera mount refused: wait (at most lockstep_startup_timeout) until the graph can take it.
  ros::NodeHandle& nh = getNodeHandle();
  const ros::WallTime mount_give_up = ros::WallTime::now() + ros::WallDuration(lockstep_mount_wait_);
  const ros::WallTime give_up = ros::WallTime::now() + ros::WallDuration(lockstep_startup_timeout_);
  std::string missing;
  while (!stop_ && ros::ok()) {
    missing.clear();
    if (status_sub_.getNumPublishers() == 0) missing = "a publisher of " + status_sub_.getTopic();
    for (const std::string& topic : lockstep_ready_topics_) {
      const std::string resolved = nh.resolveName(topic);
      // The player's own subscriptions do not count: a recorder must be listening too.
      const bool own = resolved == status_sub_.getTopic() || (map_sub_ && resolved == map_sub_.getTopic());
      if (missing.empty() && !masterListsSubscriber(resolved, own ? ros::this_node::getName() : ""))
        missing = "a subscriber of " + resolved;
    }
    // Within lockstep_mount_wait only: robot_state_publisher may have latched it before this player listened.
    if (missing.empty() && tf_listener_ && ros::WallTime::now() < mount_give_up &&
        !tf_buffer_.canTransform(lockstep_mount_frame_, frame_id_, ros::Time(0)))
      missing = "the transform " + lockstep_mount_frame_ + " -> " + frame_id_;
    if (missing.empty() || ros::WallTime::now() > give_up) break;
    NODELET_INFO_THROTTLE(5.0, "lock-step: waiting for %s", missing.c_str());
    ros::WallDuration(0.05).sleep();
  }
  if (!missing.empty() && !stop_ && ros::ok())
    NODELET_WARN("lock-step: still no %s after %.0f s: starting anyway", missing.c_str(), lockstep_startup_timeout_);
  // Without anyone acknowledging frames, a map cannot be waited for (and says nothing about drops).
  const bool map_acknowledges = map_sub_ && map_sub_.getNumPublishers() > 0;
  gate_.setMapAcknowledges(map_acknowledges);
  tf_listener_.reset();
  if (map_sub_ && !map_acknowledges)
    NODELET_WARN("lock-step: nobody publishes %s: not waiting for the map", map_sub_.getTopic().c_str());
  return !stop_ && ros::ok();
}

void DatasetPlayerNodelet::run() {
  // The player's own thread: whatever escapes must end playback with a reason, not the manager.
  try {
    play();
  } catch (const std::exception& ex) {
    NODELET_ERROR("playback stopped: %s", ex.what());
  } catch (...) {
    NODELET_ERROR("playback stopped by an unknown exception");
  }
  std_msgs::Bool done;
  done.data = true;
  done_pub_.publish(done);
  if (shutdown_when_done_ && !stop_) {
    NODELET_INFO("shutdown_when_done: shutting the manager down");
    ros::requestShutdown();
  }
}

void DatasetPlayerNodelet::play() {
  TumDataset dataset;
  const std::string error = dataset_dir_.empty() ? "the parameter 'dataset' is not set" : dataset.open(dataset_dir_);
  if (!error.empty()) {
    NODELET_ERROR("cannot play the dataset: %s", error.c_str());
    return;
  }
  if (dataset.skippedLines() > 0)
    NODELET_WARN("associations.txt: %d lines skipped (first: %s)", dataset.skippedLines(),
                 dataset.firstSkipReason().c_str());
  const int size = static_cast<int>(dataset.size());
  const int first = std::max(0, std::min(start_, size - 1));
  const int last = end_ < 0 ? size : std::max(first + 1, std::min(end_, size));  // one past the last frame
  struct stat st;
  const std::string odom_path = dataset_dir_ + "/odometry.txt";
  if (::stat(odom_path.c_str(), &st) == 0) {
    std::ifstream in(odom_path);
    std::string first_problem;
    const int bad = parseBaseOdometry(in, odometry_, first_problem);
    NODELET_INFO("odometry.txt: %zu base poses%s", odometry_.size(),
                 bad > 0 ? (", " + std::to_string(bad) + " lines skipped (first: " + first_problem + ")").c_str() : "");
  }

  std::vector<RgbdFrame> preloaded;
  if (preload_) {
    preloaded.resize(last - first);
    for (int i = first; i < last && !stop_; ++i) {
      const std::string e = dataset.load(i, preloaded[i - first]);
      if (!e.empty()) NODELET_WARN("frame %d: %s", i, e.c_str());
    }
    NODELET_INFO("preloaded %d frames", last - first);
  }

  if (publish_clock_ && stamp_mode_ == "dataset") {
    // Time starts at the first frame's stamp right away, not at 0: nodes waiting for time see a sensible one.
    rosgraph_msgs::Clock clock;
    if (toRosTime(dataset.entries()[first].rgb_stamp + stamp_offset_, clock.clock)) clock_pub_.publish(clock);
  }
  if (wait_for_subscribers_) {
    bool told = false;
    while (!stop_ && ros::ok() && (rgb_pub_.getNumSubscribers() == 0 || depth_pub_.getNumSubscribers() == 0)) {
      if (!told) NODELET_INFO("waiting for subscribers on %s and %s", rgb_pub_.getTopic().c_str(), depth_pub_.getTopic().c_str());
      told = true;
      ros::WallDuration(0.05).sleep();
    }
  }
  if (lockstep_ && !waitForGraph()) return;
  if (start_delay_ > 0.0) sleepUntil(ros::WallTime::now() + ros::WallDuration(start_delay_));

  const double t_first = dataset.entries()[first].rgb_stamp, t_last = dataset.entries()[last - 1].rgb_stamp;
  const double period = last - first > 1 ? (t_last - t_first) / (last - first - 1) : 1.0 / rate_;
  // Each pass starts one frame period after the previous one ended, so stamps only ever increase.
  const double pass_length = t_last - t_first + period;
  const ros::WallTime wall_start = ros::WallTime::now();
  RgbdFrame frame;
  int failures = 0, passes = 0, no_status = 0, no_map = 0;
  long tick = 0;
  for (int pass = 0; !stop_ && ros::ok(); ++pass) {
    std::size_t next_odom = 0;
    for (int i = first; i < last && !stop_ && ros::ok(); ++i, ++tick) {
      // In lock-step the rate is a ceiling: a frame goes when it is due and the last one is through.
      if (!sleepUntil(wall_start + ros::WallDuration(tick / rate_))) break;
      const RgbdFrame* f = &frame;
      std::string e;
      if (preload_) {
        f = &preloaded[i - first];
        if (f->bgr.empty()) e = "not loaded";
      } else {
        e = dataset.load(i, frame);
      }
      const double shift = pass * pass_length + stamp_offset_;
      ros::Time stamp = ros::Time::now();
      if (e.empty() && stamp_mode_ != "now" && !toRosTime(f->stamp + shift, stamp))
        e = "stamp " + std::to_string(f->stamp + shift) + " s (dataset stamp plus offset and loops) is outside what "
            "ros::Time holds";
      if (!e.empty()) {
        ++failures;
        NODELET_WARN_THROTTLE(5.0, "frame %d skipped: %s", i, e.c_str());
        continue;
      }
      if (publish_clock_) {
        rosgraph_msgs::Clock clock;
        clock.clock = stamp;
        clock_pub_.publish(clock);
      }
      for (; next_odom < odometry_.size() && odometry_[next_odom].stamp <= f->stamp; ++next_odom) {
        ros::Time odom_stamp = stamp;
        if (stamp_mode_ != "now" && !toRosTime(odometry_[next_odom].stamp + shift, odom_stamp)) continue;
        publishOdometry(odometry_[next_odom], odom_stamp);
      }
      gate_.expect(static_cast<int64_t>(stamp.toNSec()));
      if (!publishFrame(*f, stamp)) {
        ++failures;
        continue;
      }
      if (!lockstep_) continue;
      const LockstepGate::Outcome outcome =
          gate_.wait(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(lockstep_timeout_)));
      if (outcome == LockstepGate::Outcome::kNoStatus || outcome == LockstepGate::Outcome::kNoMap) {
        ++(outcome == LockstepGate::Outcome::kNoStatus ? no_status : no_map);
        NODELET_WARN_THROTTLE(5.0, "lock-step: frame %d (%.6f s) got no %s in %.1f s: publishing the next one", i,
                              stamp.toSec(), outcome == LockstepGate::Outcome::kNoStatus ? "status" : "map acknowledgement",
                              lockstep_timeout_);
      }
    }
    ++passes;
    if (!loop_ || (loop_count_ > 0 && passes >= loop_count_)) break;
  }
  const double wall = (ros::WallTime::now() - wall_start).toSec();
  NODELET_INFO("done: %u frames in %d passes over %.1f s (%.1f Hz)%s%s", published_.load(), passes, wall,
               wall > 0 ? published_.load() / wall : 0.0,
               failures ? (", " + std::to_string(failures) + " unreadable frames skipped").c_str() : "",
               lockstep_ ? ("; lock-step: " + std::to_string(no_status) + " frames timed out without a status, " +
                            std::to_string(no_map) + " without the map's acknowledgement").c_str() : "");
}

bool DatasetPlayerNodelet::publishFrame(const RgbdFrame& frame, const ros::Time& stamp) {
  std_msgs::Header header;
  header.seq = published_.load();
  header.stamp = stamp;
  header.frame_id = frame_id_;
  const sensor_msgs::CameraInfoPtr info = boost::make_shared<sensor_msgs::CameraInfo>();
  const sensor_msgs::ImagePtr depth = boost::make_shared<sensor_msgs::Image>();
  const sensor_msgs::ImagePtr rgb = boost::make_shared<sensor_msgs::Image>();
  convert::modelToCameraInfo(frame.camera, *info);
  std::string e = convert::metresToDepthImage(frame.depth, depth_encoding_, *depth);
  if (e.empty()) e = convert::bgrToImage(frame.bgr, colour_encoding_, *rgb);
  if (!e.empty()) {
    NODELET_WARN_THROTTLE(5.0, "frame at %.6f s skipped: %s", stamp.toSec(), e.c_str());
    return false;
  }
  info->header = depth->header = rgb->header = header;
  // camera_info first: the front-end pairs colour with depth and takes the newest camera_info.
  info_pub_.publish(info);
  depth_pub_.publish(depth);
  rgb_pub_.publish(rgb);
  ++published_;
  diagnostics_.tick(stamp);
  return true;
}

void DatasetPlayerNodelet::publishOdometry(const BaseOdometry& o, const ros::Time& stamp) {
  const nav_msgs::OdometryPtr odom = boost::make_shared<nav_msgs::Odometry>();
  odom->header.stamp = stamp;
  odom->header.frame_id = odom_frame_;
  odom->child_frame_id = odom_child_frame_;
  odom->pose.pose.position.x = o.x;
  odom->pose.pose.position.y = o.y;
  odom->pose.pose.orientation.z = std::sin(0.5 * o.theta);
  odom->pose.pose.orientation.w = std::cos(0.5 * o.theta);
  // Planar wheel odometry: x, y and yaw are measured, z, roll and pitch are fixed by the floor.
  const double variances[6] = {1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-3};
  for (int i = 0; i < 6; ++i) odom->pose.covariance[i * 7] = variances[i];
  odom_pub_.publish(odom);
  if (tf_broadcaster_) {
    geometry_msgs::TransformStamped t;
    t.header = odom->header;
    t.child_frame_id = odom_child_frame_;
    t.transform.translation.x = o.x;
    t.transform.translation.y = o.y;
    t.transform.rotation = odom->pose.pose.orientation;
    tf_broadcaster_->sendTransform(t);
  }
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::DatasetPlayerNodelet, nodelet::Nodelet)
