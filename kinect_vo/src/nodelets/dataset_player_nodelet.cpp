// kinect_vo/DatasetPlayer: a TUM-format directory (associations.txt, rgb/, depth/, dataset.yaml) published as
// camera topics at a chosen rate, as a simulated Kinect: camera/rgb/image_raw, camera/depth_registered/image_raw
// (16UC1 [mm] or 32FC1 [m]), camera/rgb/camera_info; odometry.txt (t x y theta of the base per line), when the
// directory has one, as nav_msgs/Odometry on base_odom. Loops keep time running forward.

#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <boost/make_shared.hpp>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <std_msgs/Bool.h>
#include <tf2_ros/transform_broadcaster.h>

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
  void publishFrame(const RgbdFrame& frame, const ros::Time& stamp);
  void publishOdometry(const BaseOdometry& o, const ros::Time& stamp);
  std::string readOdometry(const std::string& path);

  // Parameters.
  std::string dataset_dir_, stamp_mode_ = "dataset", frame_id_ = "camera_rgb_optical_frame";
  std::string colour_encoding_ = "bgr8", depth_encoding_ = "16UC1";
  std::string odom_frame_ = "odom", odom_child_frame_ = "base_footprint";
  double rate_ = 30.0, stamp_offset_ = 0.0, start_delay_ = 0.0;
  int start_ = 0, end_ = -1, loop_count_ = 0;
  bool loop_ = false, publish_clock_ = false, shutdown_when_done_ = false, preload_ = false;
  bool wait_for_subscribers_ = true, odom_tf_ = false;

  ros::Publisher rgb_pub_, depth_pub_, info_pub_, odom_pub_, done_pub_, clock_pub_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_broadcaster_;
  StreamDiagnostics diagnostics_;
  std::vector<BaseOdometry> odometry_;
  std::atomic<bool> stop_{false};
  std::atomic<uint32_t> published_{0};
  std::thread worker_;
};

DatasetPlayerNodelet::~DatasetPlayerNodelet() {
  stop_ = true;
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
  while (!frame_id_.empty() && frame_id_[0] == '/') frame_id_.erase(0, 1);
  pnh.param("colour_encoding", colour_encoding_, colour_encoding_);
  pnh.param("depth_encoding", depth_encoding_, depth_encoding_);
  pnh.param("preload", preload_, preload_);
  pnh.param("wait_for_subscribers", wait_for_subscribers_, wait_for_subscribers_);
  pnh.param("start_delay", start_delay_, start_delay_);
  pnh.param("shutdown_when_done", shutdown_when_done_, shutdown_when_done_);
  pnh.param("odometry/frame_id", odom_frame_, odom_frame_);
  pnh.param("odometry/child_frame_id", odom_child_frame_, odom_child_frame_);
  pnh.param("odometry/publish_tf", odom_tf_, odom_tf_);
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
  worker_ = std::thread(&DatasetPlayerNodelet::run, this);
}

std::string DatasetPlayerNodelet::readOdometry(const std::string& path) {
  std::ifstream in(path);
  std::string first_problem;
  const int bad = parseBaseOdometry(in, odometry_, first_problem);
  return bad > 0 ? std::to_string(bad) + " lines skipped (first: " + first_problem + ")" : std::string();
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
    const std::string warning = readOdometry(odom_path);
    NODELET_INFO("odometry.txt: %zu base poses%s%s", odometry_.size(), warning.empty() ? "" : ", ", warning.c_str());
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
  if (start_delay_ > 0.0) sleepUntil(ros::WallTime::now() + ros::WallDuration(start_delay_));

  const double t_first = dataset.entries()[first].rgb_stamp, t_last = dataset.entries()[last - 1].rgb_stamp;
  const double period = last - first > 1 ? (t_last - t_first) / (last - first - 1) : 1.0 / rate_;
  // Each pass starts one frame period after the previous one ended, so stamps only ever increase.
  const double pass_length = t_last - t_first + period;
  const ros::WallTime wall_start = ros::WallTime::now();
  RgbdFrame frame;
  int failures = 0, passes = 0;
  long tick = 0;
  for (int pass = 0; !stop_ && ros::ok(); ++pass) {
    std::size_t next_odom = 0;
    for (int i = first; i < last && !stop_ && ros::ok(); ++i, ++tick) {
      if (!sleepUntil(wall_start + ros::WallDuration(tick / rate_))) break;
      const RgbdFrame* f = &frame;
      std::string e;
      if (preload_) {
        f = &preloaded[i - first];
        if (f->bgr.empty()) e = "not loaded";
      } else {
        e = dataset.load(i, frame);
      }
      if (!e.empty()) {
        ++failures;
        NODELET_WARN_THROTTLE(5.0, "frame %d skipped: %s", i, e.c_str());
        continue;
      }
      const double shift = pass * pass_length + stamp_offset_;
      ros::Time stamp = ros::Time::now();
      if (stamp_mode_ != "now" && !toRosTime(f->stamp + shift, stamp)) {
        ++failures;
        NODELET_WARN_THROTTLE(5.0, "frame %d skipped: stamp %.3f s (dataset stamp plus offset and loops) is "
                              "outside what ros::Time holds", i, f->stamp + shift);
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
      publishFrame(*f, stamp);
    }
    ++passes;
    if (!loop_ || (loop_count_ > 0 && passes >= loop_count_)) break;
  }
  const double wall = (ros::WallTime::now() - wall_start).toSec();
  NODELET_INFO("done: %u frames in %d passes over %.1f s (%.1f Hz)%s", published_.load(), passes, wall,
               wall > 0 ? published_.load() / wall : 0.0,
               failures ? (", " + std::to_string(failures) + " unreadable frames skipped").c_str() : "");
}

void DatasetPlayerNodelet::publishFrame(const RgbdFrame& frame, const ros::Time& stamp) {
  namespace enc = sensor_msgs::image_encodings;
  std_msgs::Header header;
  header.seq = published_.load();
  header.stamp = stamp;
  header.frame_id = frame_id_;

  const CameraModel& c = frame.camera;
  const sensor_msgs::CameraInfoPtr info = boost::make_shared<sensor_msgs::CameraInfo>();
  info->header = header;
  info->width = c.width;
  info->height = c.height;
  info->distortion_model = "plumb_bob";
  info->D.assign(c.distortion.begin(), c.distortion.end());
  info->K = {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0};
  info->R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info->P = {c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0};

  const sensor_msgs::ImagePtr depth = boost::make_shared<sensor_msgs::Image>();
  depth->header = header;
  depth->height = frame.depth.rows;
  depth->width = frame.depth.cols;
  depth->is_bigendian = false;
  if (depth_encoding_ == "16UC1") {
    // The core holds metres (TUM: raw / 5000); REP-118 integer depth is millimetres, 0 = no measurement.
    depth->encoding = enc::TYPE_16UC1;
    depth->step = depth->width * 2;
    depth->data.resize(depth->step * depth->height);
    for (int r = 0; r < frame.depth.rows; ++r) {
      const float* in = frame.depth.ptr<float>(r);
      uint16_t* out = reinterpret_cast<uint16_t*>(&depth->data[r * depth->step]);
      for (int col = 0; col < frame.depth.cols; ++col)
        out[col] = in[col] > 0.0f ? static_cast<uint16_t>(std::min(65535.0f, std::round(in[col] * 1000.0f))) : 0;
    }
  } else {
    depth->encoding = enc::TYPE_32FC1;
    depth->step = depth->width * 4;
    depth->data.resize(depth->step * depth->height);
    for (int r = 0; r < frame.depth.rows; ++r) {
      const float* in = frame.depth.ptr<float>(r);
      float* out = reinterpret_cast<float*>(&depth->data[r * depth->step]);
      for (int col = 0; col < frame.depth.cols; ++col) out[col] = in[col] > 0.0f ? in[col] : NAN;  // REP-118
    }
  }

  const sensor_msgs::ImagePtr rgb = boost::make_shared<sensor_msgs::Image>();
  rgb->header = header;
  rgb->height = frame.bgr.rows;
  rgb->width = frame.bgr.cols;
  rgb->is_bigendian = false;
  rgb->encoding = colour_encoding_;
  rgb->step = rgb->width * 3;
  rgb->data.resize(rgb->step * rgb->height);
  cv::Mat view(frame.bgr.rows, frame.bgr.cols, CV_8UC3, rgb->data.data(), rgb->step);
  if (colour_encoding_ == "rgb8") cv::cvtColor(frame.bgr, view, cv::COLOR_BGR2RGB);
  else frame.bgr.copyTo(view);

  // camera_info first: the front-end pairs colour with depth and takes the newest camera_info.
  info_pub_.publish(info);
  depth_pub_.publish(depth);
  rgb_pub_.publish(rgb);
  ++published_;
  diagnostics_.tick(stamp);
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
