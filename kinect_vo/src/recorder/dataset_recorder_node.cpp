// dataset_recorder: records the thesis's dataset format from the Kinect topics and the base's odometry: a
// TUM-style directory of RGB and 16-bit depth PNGs with rgb.txt, depth.txt, associations.txt, dataset.yaml
// (camera) and odometry.txt (t x y theta of the base per frame), written by kinect_vo::TumDatasetWriter and
// read back by TumDataset (kinect_vo_offline, the DatasetPlayer) and parseBaseOdometry.
//
// Subscribes camera/rgb/image_raw, camera/depth_registered/image_raw (paired by time), camera/rgb/camera_info
// and odom (nav_msgs/Odometry of the base, e.g. kobuki_bridge's). Parameters (private):
//   output_dir       string, default ~/kobuki_datasets/<name>: the dataset directory (a leading ~ is $HOME);
//                    one that already holds a dataset.yaml is refused
//   name             string, default recording_<date>_<time>: dataset.yaml's name
//   max_frames       int, default 0 (unlimited): stop after this many frames
//   sync_tolerance   double [s], default 0.02: largest RGB/depth stamp difference of a pair
//   odom_tolerance   double [s], default 0.1: largest distance from a frame to the odometry around it
//   require_odometry bool, default true: frames without a base pose are dropped (else recorded at 0 0 0)
//   frame_stride     int, default 1: keep every n-th pair
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <memory>
#include <mutex>

#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/tum_dataset.h"

namespace kinect_vo {

class DatasetRecorder {
 public:
  DatasetRecorder() : pnh_("~") {
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof(date), "recording_%Y%m%d_%H%M%S", std::localtime(&now));
    pnh_.param("name", name_, std::string(date));
    const char* home = std::getenv("HOME");
    pnh_.param("output_dir", output_dir_, std::string(home ? home : ".") + "/kobuki_datasets/" + name_);
    if (!output_dir_.empty() && output_dir_[0] == '~' && home) output_dir_ = std::string(home) + output_dir_.substr(1);
    pnh_.param("max_frames", max_frames_, 0);
    pnh_.param("sync_tolerance", sync_tolerance_, 0.02);
    pnh_.param("odom_tolerance", odom_tolerance_, 0.1);
    pnh_.param("require_odometry", require_odometry_, true);
    pnh_.param("frame_stride", frame_stride_, 1);
    if (frame_stride_ < 1) {
      ROS_WARN("dataset_recorder: frame_stride must be >= 1; using 1");
      frame_stride_ = 1;
    }
    if (!(sync_tolerance_ > 0.0) || !(odom_tolerance_ > 0.0) || !std::isfinite(sync_tolerance_) ||
        !std::isfinite(odom_tolerance_)) {
      ROS_WARN("dataset_recorder: sync_tolerance and odom_tolerance must be finite and > 0; using 0.02 s and 0.1 s");
      sync_tolerance_ = 0.02;
      odom_tolerance_ = 0.1;
    }

    std::string error;
    if (!writer_.open(output_dir_, name_, error)) {
      ROS_FATAL("dataset_recorder: %s", error.c_str());
      ok_ = false;
      return;
    }
    rgb_sub_.subscribe(nh_, "camera/rgb/image_raw", 5);
    depth_sub_.subscribe(nh_, "camera/depth_registered/image_raw", 5);
    sync_ = std::make_unique<Sync>(Policy(10), rgb_sub_, depth_sub_);
    sync_->setMaxIntervalDuration(ros::Duration(sync_tolerance_));
    sync_->registerCallback(&DatasetRecorder::onFrames, this);
    info_sub_ = nh_.subscribe("camera/rgb/camera_info", 1, &DatasetRecorder::onCameraInfo, this);
    odom_sub_ = nh_.subscribe("odom", 100, &DatasetRecorder::onOdometry, this);
    ROS_INFO(
        "dataset_recorder: writing '%s' to %s from %s + %s (intrinsics %s, base pose %s); max_frames %d, "
        "stride %d, sync %.3f s, odometry %.3f s%s",
        name_.c_str(), output_dir_.c_str(), rgb_sub_.getTopic().c_str(), depth_sub_.getTopic().c_str(),
        info_sub_.getTopic().c_str(), odom_sub_.getTopic().c_str(), max_frames_, frame_stride_, sync_tolerance_,
        odom_tolerance_, require_odometry_ ? " (required)" : "");
    start_check_ = nh_.createWallTimer(ros::WallDuration(5.0), &DatasetRecorder::checkInputs, this, true);
  }

  ~DatasetRecorder() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      flushing_ = true;
      writeReadyFrames();
    }
    writer_.close();
    if (ok_) ROS_INFO("dataset_recorder: %d frames in %s", writer_.frames(), output_dir_.c_str());
  }

  bool ok() const { return ok_; }

 private:
  using Policy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::Image>;
  using Sync = message_filters::Synchronizer<Policy>;

  void checkInputs(const ros::WallTimerEvent&) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pairs_ == 0)
      ROS_WARN("dataset_recorder: no RGB/depth pair after 5 s; is the camera running on %s and %s?",
               rgb_sub_.getTopic().c_str(), depth_sub_.getTopic().c_str());
    if (odometry_.empty())
      ROS_WARN("dataset_recorder: no odometry on %s after 5 s%s", odom_sub_.getTopic().c_str(),
               require_odometry_ ? "; frames are dropped until it comes" : "");
  }

  void onCameraInfo(const sensor_msgs::CameraInfo::ConstPtr& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (have_camera_) return;
    CameraModel camera;
    const std::string error = convert::cameraInfoToModel(*info, camera);
    if (!error.empty()) {
      ROS_WARN_THROTTLE(5.0, "dataset_recorder: camera_info refused (%s); waiting for a usable one", error.c_str());
      return;
    }
    writer_.setCamera(camera, true);
    have_camera_ = true;
  }

  void onOdometry(const nav_msgs::Odometry::ConstPtr& odom) {
    std::lock_guard<std::mutex> lock(mutex_);
    Eigen::Isometry3d pose;
    const std::string error = convert::fromMsg(odom->pose.pose, pose);
    if (!error.empty()) {
      ROS_WARN_THROTTLE(5.0, "dataset_recorder: odometry refused (%s)", error.c_str());
      return;
    }
    BaseOdometry o;
    o.stamp = odom->header.stamp.toSec();
    o.x = pose.translation().x();
    o.y = pose.translation().y();
    o.theta = std::atan2(pose.linear()(1, 0), pose.linear()(0, 0));                 // heading of the base's x axis
    if (!odometry_.empty() && o.stamp < odometry_.back().stamp) odometry_.clear();  // time went back (bag restart)
    odometry_.push_back(o);
    while (odometry_.size() > 2 && odometry_.back().stamp - odometry_.front().stamp > 10.0) odometry_.pop_front();
    writeReadyFrames();
  }

  void onFrames(const sensor_msgs::Image::ConstPtr& rgb, const sensor_msgs::Image::ConstPtr& depth) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++pairs_;
    if ((pairs_ - 1) % frame_stride_ != 0) return;
    // A frame usually arrives before the odometry that follows it: hold it until the odometry brackets its
    // time (or it is older than odom_tolerance), then interpolate.
    pending_.emplace_back(rgb, depth);
    newest_frame_ = rgb->header.stamp;
    while (pending_.size() > 60) {
      ROS_WARN_THROTTLE(5.0, "dataset_recorder: odometry lags far behind the camera; dropping frames");
      pending_.pop_front();
    }
    writeReadyFrames();
  }

  void writeReadyFrames() {
    while (!pending_.empty()) {
      const auto [rgb, depth] = pending_.front();
      const double t = rgb->header.stamp.toSec();
      const bool bracketed = !odometry_.empty() && odometry_.back().stamp >= t;
      const bool expired = (newest_frame_ - rgb->header.stamp).toSec() > odom_tolerance_;
      if (!bracketed && !expired && !flushing_) return;
      pending_.pop_front();
      writeFrame(rgb, depth);
    }
  }

  void writeFrame(const sensor_msgs::Image::ConstPtr& rgb, const sensor_msgs::Image::ConstPtr& depth) {
    if (max_frames_ > 0 && writer_.frames() >= max_frames_) return;
    std::optional<BaseOdometry> base = baseOdometryAt(odometry_, rgb->header.stamp.toSec(), odom_tolerance_);
    if (!base) {
      if (require_odometry_) {
        ROS_WARN_THROTTLE(5.0, "dataset_recorder: no base odometry within %.2f s of frame %.3f; frame dropped",
                          odom_tolerance_, rgb->header.stamp.toSec());
        return;
      }
      base = BaseOdometry();
    }
    std::string error = convert::colourToBgr(*rgb, bgr_);
    if (error.empty()) error = convert::depthToMetres(*depth, depth_m_);
    if (!error.empty()) {
      ROS_WARN_THROTTLE(5.0, "dataset_recorder: cannot convert a frame (%s); dropped", error.c_str());
      return;
    }
    if (!writer_.addFrame(rgb->header.stamp.toSec(), bgr_, depth->header.stamp.toSec(), depth_m_, *base, error)) {
      ROS_ERROR_THROTTLE(5.0, "dataset_recorder: %s", error.c_str());
      return;
    }
    if (max_frames_ > 0 && writer_.frames() == max_frames_) {
      ROS_INFO("dataset_recorder: %d frames recorded; done", max_frames_);
      ros::shutdown();
    }
  }

  ros::NodeHandle nh_, pnh_;
  std::string name_, output_dir_;
  int max_frames_ = 0, frame_stride_ = 1;
  double sync_tolerance_ = 0.02, odom_tolerance_ = 0.1;
  bool require_odometry_ = true;
  bool ok_ = true;
  bool have_camera_ = false;
  uint64_t pairs_ = 0;
  std::mutex mutex_;
  std::deque<BaseOdometry> odometry_;
  std::deque<std::pair<sensor_msgs::Image::ConstPtr, sensor_msgs::Image::ConstPtr>> pending_;
  ros::Time newest_frame_;
  bool flushing_ = false;  ///< on shutdown: write what is pending with the odometry there is
  cv::Mat bgr_, depth_m_;  // conversion buffers, reused from frame to frame
  TumDatasetWriter writer_;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  std::unique_ptr<Sync> sync_;
  ros::Subscriber info_sub_, odom_sub_;
  ros::WallTimer start_check_;
};

}  // namespace kinect_vo

int main(int argc, char** argv) {
  ros::init(argc, argv, "dataset_recorder");
  kinect_vo::DatasetRecorder recorder;
  if (!recorder.ok()) return 1;
  ros::spin();
  return 0;
}
