// kobuki_recorder: records the thesis's dataset format from the Kinect topics and the base
// odometry: a TUM-style directory of RGB and 16-bit depth PNGs with rgb.txt, depth.txt,
// associations.txt, dataset.yaml (camera) and odometry.txt (t x y theta of the base per frame).
//
// Subscribes camera/rgb/image_raw, camera/depth_registered/image_raw (paired by time),
// camera/rgb/camera_info and odom. Parameters (private): output_dir (string, default
// ~/kobuki_datasets/<name>), name (string, default recording_<date>_<time>), max_frames (int, 0 =
// unlimited), sync_tolerance (double, 0.02 s: max RGB/depth stamp difference), odom_tolerance
// (double, 0.1 s: max distance from a frame to the odometry around it), require_odometry (bool,
// true: frames without a base pose are dropped), frame_stride (int, 1: keep every n-th pair).
#include <cstdlib>
#include <ctime>
#include <deque>
#include <mutex>

#include <cv_bridge/cv_bridge.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "kobuki_bridge/ros/conversions.h"
#include "kobuki_bridge/odometry.h"
#include "kobuki_bridge/tum_writer.h"

namespace kobuki_bridge
{
class KobukiRecorder
{
public:
  KobukiRecorder() : pnh_("~")
  {
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof(date), "recording_%Y%m%d_%H%M%S", std::localtime(&now));
    pnh_.param("name", name_, std::string(date));
    const char* home = std::getenv("HOME");
    pnh_.param("output_dir", output_dir_, std::string(home ? home : ".") + "/kobuki_datasets/" + name_);
    if (!output_dir_.empty() && output_dir_[0] == '~' && home)
      output_dir_ = std::string(home) + output_dir_.substr(1);
    pnh_.param("max_frames", max_frames_, 0);
    pnh_.param("sync_tolerance", sync_tolerance_, 0.02);
    pnh_.param("odom_tolerance", odom_tolerance_, 0.1);
    pnh_.param("require_odometry", require_odometry_, true);
    pnh_.param("frame_stride", frame_stride_, 1);
    if (frame_stride_ < 1)
    {
      ROS_WARN("kobuki_recorder: frame_stride must be >= 1; using 1");
      frame_stride_ = 1;
    }
    if (!(sync_tolerance_ > 0.0) || !(odom_tolerance_ > 0.0))
    {
      ROS_WARN("kobuki_recorder: sync_tolerance and odom_tolerance must be > 0; using 0.02 s and 0.1 s");
      sync_tolerance_ = 0.02;
      odom_tolerance_ = 0.1;
    }

    std::string error;
    if (!writer_.open(output_dir_, name_, error))
    {
      ROS_FATAL("kobuki_recorder: %s", error.c_str());
      ok_ = false;
      return;
    }
    rgb_sub_.subscribe(nh_, "camera/rgb/image_raw", 5);
    depth_sub_.subscribe(nh_, "camera/depth_registered/image_raw", 5);
    sync_ = std::make_unique<Sync>(Policy(10), rgb_sub_, depth_sub_);
    sync_->setMaxIntervalDuration(ros::Duration(sync_tolerance_));
    sync_->registerCallback(&KobukiRecorder::onFrames, this);
    info_sub_ = nh_.subscribe("camera/rgb/camera_info", 1, &KobukiRecorder::onCameraInfo, this);
    odom_sub_ = nh_.subscribe("odom", 100, &KobukiRecorder::onOdometry, this);
    ROS_INFO("kobuki_recorder: writing '%s' to %s from %s + %s (intrinsics %s, base pose %s); max_frames %d, stride %d, "
             "sync %.3f s, odometry %.3f s%s",
             name_.c_str(), output_dir_.c_str(), rgb_sub_.getTopic().c_str(), depth_sub_.getTopic().c_str(),
             info_sub_.getTopic().c_str(), odom_sub_.getTopic().c_str(), max_frames_, frame_stride_, sync_tolerance_,
             odom_tolerance_, require_odometry_ ? " (required)" : "");
    start_check_ = nh_.createWallTimer(ros::WallDuration(5.0), &KobukiRecorder::checkInputs, this, true);
  }

  ~KobukiRecorder()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      flushing_ = true;
      writeReadyFrames();
    }
    writer_.close();
    if (ok_)
      ROS_INFO("kobuki_recorder: %d frames in %s", writer_.frames(), output_dir_.c_str());
  }

  bool ok() const { return ok_; }

private:
  using Policy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::Image>;
  using Sync = message_filters::Synchronizer<Policy>;

  void checkInputs(const ros::WallTimerEvent&)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pairs_ == 0)
      ROS_WARN("kobuki_recorder: no RGB/depth pair after 5 s; is the camera running on %s and %s?",
               rgb_sub_.getTopic().c_str(), depth_sub_.getTopic().c_str());
    if (odometry_.empty())
      ROS_WARN("kobuki_recorder: no odometry on %s after 5 s%s", odom_sub_.getTopic().c_str(),
               require_odometry_ ? "; frames are dropped until it comes" : "");
  }

  void onCameraInfo(const sensor_msgs::CameraInfo::ConstPtr& info)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (have_camera_)
      return;
    CameraIntrinsics c;
    c.width = static_cast<int>(info->width);
    c.height = static_cast<int>(info->height);
    c.fx = info->K[0];
    c.fy = info->K[4];
    c.cx = info->K[2];
    c.cy = info->K[5];
    for (std::size_t i = 0; i < 5 && i < info->D.size(); ++i)
      c.distortion[i] = info->D[i];
    writer_.setCamera(c, true);
    have_camera_ = true;
  }

  void onOdometry(const nav_msgs::Odometry::ConstPtr& odom)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!odometry_.empty() && odom->header.stamp < odometry_.back()->header.stamp)
      odometry_.clear();  // time went backwards (bag restarted)
    odometry_.push_back(odom);
    while (odometry_.size() > 2 &&
           (odometry_.back()->header.stamp - odometry_.front()->header.stamp).toSec() > 10.0)
      odometry_.pop_front();
    writeReadyFrames();
  }

  /// Base pose at t [s], interpolated between the odometry messages around it.
  std::optional<BasePose> poseAt(const ros::Time& t) const
  {
    if (odometry_.empty())
      return std::nullopt;
    auto toPose = [](const nav_msgs::Odometry& o) {
      BasePose p;
      p.x = o.pose.pose.position.x;
      p.y = o.pose.pose.position.y;
      p.theta = convert::quaternionToYaw(o.pose.pose.orientation);
      return p;
    };
    if (t <= odometry_.front()->header.stamp)
    {
      if ((odometry_.front()->header.stamp - t).toSec() > odom_tolerance_)
        return std::nullopt;
      return toPose(*odometry_.front());
    }
    for (std::size_t i = 1; i < odometry_.size(); ++i)
    {
      const auto& a = *odometry_[i - 1];
      const auto& b = *odometry_[i];
      if (t > b.header.stamp)
        continue;
      const double span = (b.header.stamp - a.header.stamp).toSec();
      if (span > 2.0 * odom_tolerance_)
        return std::nullopt;  // a gap in odometry around the frame
      const double w = span > 0.0 ? (t - a.header.stamp).toSec() / span : 0.0;
      const BasePose pa = toPose(a), pb = toPose(b);
      BasePose p;
      p.x = pa.x + w * (pb.x - pa.x);
      p.y = pa.y + w * (pb.y - pa.y);
      p.theta = normalizeAngle(pa.theta + w * normalizeAngle(pb.theta - pa.theta));
      return p;
    }
    if ((t - odometry_.back()->header.stamp).toSec() > odom_tolerance_)
      return std::nullopt;
    return toPose(*odometry_.back());
  }

  void onFrames(const sensor_msgs::Image::ConstPtr& rgb, const sensor_msgs::Image::ConstPtr& depth)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++pairs_;
    if ((pairs_ - 1) % frame_stride_ != 0)
      return;
    // A frame usually arrives before the odometry that follows it: hold it until the odometry
    // brackets its time (or it is older than odom_tolerance), then interpolate.
    pending_.emplace_back(rgb, depth);
    newest_frame_ = rgb->header.stamp;
    while (pending_.size() > 60)
    {
      ROS_WARN_THROTTLE(5.0, "kobuki_recorder: odometry lags far behind the camera; dropping frames");
      pending_.pop_front();
    }
    writeReadyFrames();
  }

  void writeReadyFrames()
  {
    while (!pending_.empty())
    {
      const auto [rgb, depth] = pending_.front();
      const ros::Time t = rgb->header.stamp;
      const bool bracketed = !odometry_.empty() && odometry_.back()->header.stamp >= t;
      const bool expired = (newest_frame_ - t).toSec() > odom_tolerance_;
      if (!bracketed && !expired && !flushing_)
        return;
      pending_.pop_front();
      writeFrame(rgb, depth);
    }
  }

  void writeFrame(const sensor_msgs::Image::ConstPtr& rgb, const sensor_msgs::Image::ConstPtr& depth)
  {
    if (max_frames_ > 0 && writer_.frames() >= max_frames_)
      return;
    std::optional<BasePose> pose = poseAt(rgb->header.stamp);
    if (!pose)
    {
      if (require_odometry_)
      {
        ROS_WARN_THROTTLE(5.0, "kobuki_recorder: no base odometry within %.2f s of frame %.3f; frame dropped",
                          odom_tolerance_, rgb->header.stamp.toSec());
        return;
      }
      pose = BasePose();
    }
    cv_bridge::CvImageConstPtr rgb_image, depth_image;
    try
    {
      rgb_image = cv_bridge::toCvShare(rgb, sensor_msgs::image_encodings::RGB8);
      if (depth->encoding != sensor_msgs::image_encodings::TYPE_16UC1 &&
          depth->encoding != sensor_msgs::image_encodings::MONO16 &&
          depth->encoding != sensor_msgs::image_encodings::TYPE_32FC1)
      {
        ROS_WARN_THROTTLE(5.0, "kobuki_recorder: depth encoding '%s' is neither 16UC1 [mm] nor 32FC1 [m]; frame dropped",
                          depth->encoding.c_str());
        return;
      }
      depth_image = cv_bridge::toCvShare(depth);
    }
    catch (const cv_bridge::Exception& e)
    {
      ROS_WARN_THROTTLE(5.0, "kobuki_recorder: cannot convert a frame (%s); dropped", e.what());
      return;
    }
    std::string error;
    if (!writer_.addFrame(rgb->header.stamp.toSec(), rgb_image->image, depth->header.stamp.toSec(), depth_image->image,
                          *pose, error))
    {
      ROS_ERROR_THROTTLE(5.0, "kobuki_recorder: %s", error.c_str());
      return;
    }
    if (max_frames_ > 0 && writer_.frames() == max_frames_)
    {
      ROS_INFO("kobuki_recorder: %d frames recorded; done", max_frames_);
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
  std::deque<nav_msgs::Odometry::ConstPtr> odometry_;
  std::deque<std::pair<sensor_msgs::Image::ConstPtr, sensor_msgs::Image::ConstPtr>> pending_;
  ros::Time newest_frame_;
  bool flushing_ = false;  ///< on shutdown: write what is pending with the odometry there is
  TumWriter writer_;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  std::unique_ptr<Sync> sync_;
  ros::Subscriber info_sub_, odom_sub_;
  ros::WallTimer start_check_;
};
}  // namespace kobuki_bridge

int main(int argc, char** argv)
{
  ros::init(argc, argv, "kobuki_recorder");
  kobuki_bridge::KobukiRecorder recorder;
  if (!recorder.ok())
    return 1;
  ros::spin();
  return 0;
}
