// kinect_vo/DatasetPlayer: a TUM-format directory (associations.txt, rgb/, depth/, dataset.yaml) published as
// camera topics at a chosen rate, as a simulated Kinect: camera/rgb/image_raw, camera/depth_registered/image_raw
// (16UC1 [mm] or 32FC1 [m]), camera/rgb/camera_info; odometry.txt (t x y theta of the base per line), when the
// directory has one, as nav_msgs/Odometry on base_odom. Loops keep time running forward.
//
// Lock-step (lockstep: true): the next frame goes out only when vo/status of the last one arrived and, for a
// tracked frame with a map that acknowledges frames (lockstep_map_topic), when the map took it; a frame that is
// not through in lockstep_timeout is reported and playback moves on. With 32FC1 depth the graph then sees
// exactly the frames kinect_vo_offline --sequential reads (test/rostest/lockstep_equality_map.test).

#include <atomic>
#include <memory>
#include <thread>

#include <boost/make_shared.hpp>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <std_msgs/Bool.h>
#include <tf2_ros/transform_broadcaster.h>

#include "kinect_vo/dataset_playback.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/lockstep_link.h"
#include "kinect_vo/ros/stream_diagnostics.h"

namespace kinect_vo {

class DatasetPlayerNodelet : public nodelet::Nodelet {
 public:
  ~DatasetPlayerNodelet() override;

 private:
  void onInit() override;
  void run();
  void play();
  bool sleepUntil(const ros::WallTime& when);
  bool publishFrame(const RgbdFrame& frame, const ros::Time& stamp);
  void publishOdometry(const BaseOdometry& o, const ros::Time& stamp);

  // Parameters.
  PlaybackOptions playback_options_;
  std::string dataset_dir_, stamp_mode_ = "dataset", frame_id_ = "camera_rgb_optical_frame";
  std::string colour_encoding_ = "bgr8", depth_encoding_ = "16UC1";
  std::string odom_frame_ = "odom", odom_child_frame_ = "base_footprint";
  double rate_ = 30.0, start_delay_ = 0.0;
  bool publish_clock_ = false, shutdown_when_done_ = false;
  bool wait_for_subscribers_ = true, odom_tf_ = false;

  ros::Publisher rgb_pub_, depth_pub_, info_pub_, odom_pub_, done_pub_, clock_pub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  StreamDiagnostics diagnostics_;
  LockstepLink lockstep_;
  std::atomic<bool> stop_{false};
  std::atomic<uint32_t> published_{0};
  std::thread worker_;
};

DatasetPlayerNodelet::~DatasetPlayerNodelet() {
  stop_ = true;
  lockstep_.stop();
  if (worker_.joinable()) worker_.join();
}

void DatasetPlayerNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.param("dataset", dataset_dir_, dataset_dir_);
  pnh.param("rate", rate_, rate_);
  PlaybackOptions& o = playback_options_;
  pnh.param("start", o.start, o.start);
  pnh.param("end", o.end, o.end);
  pnh.param("loop", o.loop, o.loop);
  pnh.param("loop_count", o.loop_count, o.loop_count);
  pnh.param("stamps", stamp_mode_, stamp_mode_);
  pnh.param("stamp_offset", o.stamp_offset, o.stamp_offset);
  pnh.param("publish_clock", publish_clock_, publish_clock_);
  pnh.param("frame_id", frame_id_, frame_id_);
  pnh.param("colour_encoding", colour_encoding_, colour_encoding_);
  pnh.param("depth_encoding", depth_encoding_, depth_encoding_);
  pnh.param("preload", o.preload, o.preload);
  pnh.param("wait_for_subscribers", wait_for_subscribers_, wait_for_subscribers_);
  pnh.param("start_delay", start_delay_, start_delay_);
  pnh.param("shutdown_when_done", shutdown_when_done_, shutdown_when_done_);
  pnh.param("odometry/frame_id", odom_frame_, odom_frame_);
  pnh.param("odometry/child_frame_id", odom_child_frame_, odom_child_frame_);
  pnh.param("odometry/publish_tf", odom_tf_, odom_tf_);
  frame_id_ = convert::normaliseFrameId(frame_id_);
  odom_frame_ = convert::normaliseFrameId(odom_frame_);
  odom_child_frame_ = convert::normaliseFrameId(odom_child_frame_);
  if (!(rate_ > 0.0)) {
    NODELET_WARN("rate %.3f Hz is not positive: using 30 Hz", rate_);
    rate_ = 30.0;
  }
  o.rate = rate_;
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
  if (lockstep_.start(nh, pnh, getName()) && depth_encoding_ == "16UC1")
    NODELET_WARN(
        "lockstep with depth_encoding 16UC1 rounds depth to millimetres: the graph does not see the "
        "dataset's depth (use 32FC1 to compare with kinect_vo_offline)");
  if (publish_clock_ && stamp_mode_ == "now")
    NODELET_WARN("publish_clock with stamps 'now' makes the clock follow itself: use stamps 'dataset'");
  if (o.loop_count > 0 && !o.loop) NODELET_WARN("loop_count %d has no effect without loop: true", o.loop_count);

  rgb_pub_ = nh.advertise<sensor_msgs::Image>("camera/rgb/image_raw", 2);
  depth_pub_ = nh.advertise<sensor_msgs::Image>("camera/depth_registered/image_raw", 2);
  info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("camera/rgb/camera_info", 2);
  odom_pub_ = nh.advertise<nav_msgs::Odometry>("base_odom", 10);
  done_pub_ = nh.advertise<std_msgs::Bool>("player/done", 1, true);
  if (publish_clock_) clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  if (odom_tf_) tf_broadcaster_.reset(new tf2_ros::TransformBroadcaster);
  std_msgs::Bool done;
  done.data = false;
  done_pub_.publish(done);
  diagnostics_.start(nh, pnh, getName(), rgb_pub_.getTopic(), 0.5 * rate_, 1.5 * rate_, 1.0);

  NODELET_INFO(
      "plays %s at %.1f Hz (frames %d..%s, loop %s%s, stamps %s%s, %s + %s) on %s, %s, %s; odometry.txt "
      "on %s; done flag on %s",
      dataset_dir_.c_str(), rate_, o.start, o.end < 0 ? "end" : std::to_string(o.end).c_str(), o.loop ? "on" : "off",
      o.loop && o.loop_count > 0 ? (", " + std::to_string(o.loop_count) + " passes").c_str() : "", stamp_mode_.c_str(),
      publish_clock_ ? ", publishing /clock" : "", colour_encoding_.c_str(), depth_encoding_.c_str(),
      rgb_pub_.getTopic().c_str(), depth_pub_.getTopic().c_str(), info_pub_.getTopic().c_str(),
      odom_pub_.getTopic().c_str(), done_pub_.getTopic().c_str());
  if (lockstep_.enabled()) NODELET_INFO("%s", lockstep_.describe().c_str());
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
  DatasetPlayback playback;
  std::string notes;
  const std::string error = dataset_dir_.empty() ? "the parameter 'dataset' is not set"
                                                 : playback.open(dataset_dir_, playback_options_, notes);
  if (!error.empty()) {
    NODELET_ERROR("cannot play the dataset: %s", error.c_str());
    return;
  }
  if (!notes.empty()) NODELET_WARN("%s", notes.c_str());
  NODELET_INFO("frames %d..%d, %zu base poses from odometry.txt", playback.first(), playback.last() - 1,
               playback.odometryCount());
  if (publish_clock_ && stamp_mode_ == "dataset") {
    // Time starts at the first frame's stamp right away, not at 0: nodes waiting for time see a sensible one.
    rosgraph_msgs::Clock clock;
    if (toRosTime(playback.firstStamp(), clock.clock)) clock_pub_.publish(clock);
  }
  if (wait_for_subscribers_) {
    NODELET_INFO("waiting for subscribers on %s and %s", rgb_pub_.getTopic().c_str(), depth_pub_.getTopic().c_str());
    while (!stop_ && ros::ok() && (rgb_pub_.getNumSubscribers() == 0 || depth_pub_.getNumSubscribers() == 0))
      ros::WallDuration(0.05).sleep();
  }
  if (lockstep_.enabled() && !lockstep_.waitForGraph(frame_id_, stop_)) return;
  if (start_delay_ > 0.0) sleepUntil(ros::WallTime::now() + ros::WallDuration(start_delay_));

  const ros::WallTime wall_start = ros::WallTime::now();
  DatasetPlayback::Item item;
  int failures = 0;
  for (long tick = 0; !stop_ && ros::ok() && playback.next(item); ++tick) {
    // In lock-step the rate is a ceiling: a frame goes when it is due and the last one is through.
    if (!sleepUntil(wall_start + ros::WallDuration(tick / rate_))) break;
    ros::Time stamp = ros::Time::now();
    for (const BaseOdometry& o : item.odometry) {
      ros::Time odom_stamp = stamp;
      if (stamp_mode_ == "now" || toRosTime(o.stamp, odom_stamp)) publishOdometry(o, odom_stamp);
    }
    if (item.error.empty() && stamp_mode_ != "now" && !toRosTime(item.stamp, stamp))
      item.error = "stamp " + std::to_string(item.stamp) +
                   " s (dataset stamp plus offset and loops) is outside "
                   "what ros::Time holds";
    if (!item.error.empty()) {
      ++failures;
      NODELET_WARN_THROTTLE(5.0, "frame %d skipped: %s", item.index, item.error.c_str());
      continue;
    }
    if (publish_clock_) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      clock_pub_.publish(clock);
    }
    lockstep_.expect(stamp);
    if (!publishFrame(*item.frame, stamp)) {
      ++failures;
      continue;
    }
    if (lockstep_.enabled()) lockstep_.waitThrough(item.index, stamp);
  }
  const double wall = (ros::WallTime::now() - wall_start).toSec();
  NODELET_INFO("done: %u frames in %d passes over %.1f s (%.1f Hz)%s%s", published_.load(), playback.passes(), wall,
               wall > 0 ? published_.load() / wall : 0.0,
               failures ? (", " + std::to_string(failures) + " unreadable frames skipped").c_str() : "",
               lockstep_.enabled() ? ("; " + lockstep_.summary()).c_str() : "");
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
  convert::baseOdometryToMsg(o, *odom);
  odom->header.stamp = stamp;
  odom->header.frame_id = odom_frame_;
  odom->child_frame_id = odom_child_frame_;
  odom_pub_.publish(odom);
  if (!tf_broadcaster_) return;
  geometry_msgs::TransformStamped t;
  t.header = odom->header;
  t.child_frame_id = odom_child_frame_;
  t.transform.translation.x = o.x;
  t.transform.translation.y = o.y;
  t.transform.rotation = odom->pose.pose.orientation;
  tf_broadcaster_->sendTransform(t);
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::DatasetPlayerNodelet, nodelet::Nodelet)
