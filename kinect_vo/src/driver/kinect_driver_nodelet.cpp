// kinect_vo/KinectDriver: a Kinect v1 through OpenNI2 (Debian's libOpenNI2 with the libfreenect plugin, or the
// stand-in plugin in tests), as the camera topics the front-end subscribes to in the same manager:
//   camera/rgb/image_raw (rgb8) + camera/rgb/camera_info,
//   camera/depth_registered/image_raw (16UC1 [mm], 0 = no measurement, registered to colour) + its camera_info,
// both in camera_rgb_optical_frame. Without depth-to-colour registration (unsupported, or registration: false)
// depth goes to camera/depth/image_raw + camera/depth/camera_info in camera_depth_optical_frame instead.
// 640x480 at 30 Hz. Depth and colour are paired by their device timestamps (the Kinect plugin has no frame sync,
// but stamps both streams from the device's one 60 MHz counter; the stand-in from its frame clock), so a frame
// that a loaded host reads late still finds its own partner (host arrival times paired such a frame with its
// neighbour); a device whose timestamps do not advance is paired by host arrival time instead. Both images and
// infos of a pair carry one stamp: the host time at which the colour frame was read, minus time_offset.
// Messages are published as shared pointers and never touched again, so subscribers in this manager get them
// without a copy.
// Streams run only while any of these topics has a subscriber. Every OpenNI call happens on one device
// thread (driver::KinectDevice, ROS-free): onInit returns at once; no device, an unplug or a silent device lead
// to a throttled message and retries until the device is back. This file only wires it to ROS.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/make_shared.hpp>
#include <camera_info_manager/camera_info_manager.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <diagnostic_updater/publisher.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>

#include "kinect_vo/driver/kinect_device.h"
#include "kinect_vo/ros/conversions.h"

namespace kinect_vo {

using driver::kFps;
using driver::kHeight;
using driver::kWidth;

class KinectDriverNodelet : public nodelet::Nodelet {
 public:
  ~KinectDriverNodelet() override;

 private:
  void onInit() override;
  bool wanted() const;
  void publishPair(driver::DevicePair& pair);
  sensor_msgs::CameraInfoPtr cameraInfo(camera_info_manager::CameraInfoManager& manager, double hfov, double vfov,
                                        const std::string& frame_id, bool& warned);
  sensor_msgs::ImagePtr image(std::vector<uint8_t>&& data, const std::string& encoding, const ros::Time& stamp,
                              const std::string& frame_id);
  void log(driver::LogLevel level, const std::string& text);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  // Parameters.
  driver::DeviceSettings settings_;
  std::string rgb_frame_id_ = "camera_rgb_optical_frame", depth_frame_id_ = "camera_depth_optical_frame";
  double time_offset_ = 0.0;                  // [s]
  double min_rate_ = 27.0, max_rate_ = 33.0;  // [Hz]

  // ROS side (thread-safe to use from the device thread).
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher rgb_pub_, depth_registered_pub_, depth_pub_;
  std::unique_ptr<camera_info_manager::CameraInfoManager> rgb_info_manager_, depth_info_manager_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<diagnostic_updater::TopicDiagnostic> rgb_diagnostic_, depth_diagnostic_;
  ros::WallTimer diagnostics_timer_;
  bool rgb_info_warned_ = false, depth_info_warned_ = false;  // device thread only

  std::unique_ptr<driver::KinectDevice> device_;  // last: its thread uses everything above
};

KinectDriverNodelet::~KinectDriverNodelet() {
  diagnostics_timer_.stop();
  if (!device_) return;
  device_->stop();
  const driver::DeviceStatus st = device_->status();
  const driver::CostStats::Snapshot cost = device_->cost();
  NODELET_INFO(
      "stopped: %lu pairs published, per-pair cost mean %.3f ms max %.3f ms, dropped %lu (unpaired %lu, "
      "device index gaps %lu), corrupt %lu, reconnects %lu",
      static_cast<unsigned long>(st.paired), cost.mean_ms, cost.max_ms,
      static_cast<unsigned long>(st.unpaired + st.index_gaps), static_cast<unsigned long>(st.unpaired),
      static_cast<unsigned long>(st.index_gaps), static_cast<unsigned long>(st.corrupt),
      static_cast<unsigned long>(st.reconnects));
}

void KinectDriverNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.param("device_uri", settings_.uri, settings_.uri);
  pnh.param("rgb_frame_id", rgb_frame_id_, rgb_frame_id_);
  pnh.param("depth_frame_id", depth_frame_id_, depth_frame_id_);
  rgb_frame_id_ = convert::normaliseFrameId(rgb_frame_id_);
  depth_frame_id_ = convert::normaliseFrameId(depth_frame_id_);
  pnh.param("registration", settings_.registration, settings_.registration);
  pnh.param("pair_tolerance", settings_.pair_tolerance, settings_.pair_tolerance);
  pnh.param("time_offset", time_offset_, time_offset_);
  pnh.param("retry_period", settings_.retry_period, settings_.retry_period);
  pnh.param("frame_timeout", settings_.frame_timeout, settings_.frame_timeout);
  pnh.param("diagnostics/min_rate", min_rate_, min_rate_);
  pnh.param("diagnostics/max_rate", max_rate_, max_rate_);
  std::string rgb_url, depth_url, rgb_name = "kinect_rgb", depth_name = "kinect_depth";
  pnh.param("rgb_camera_info_url", rgb_url, rgb_url);
  pnh.param("depth_camera_info_url", depth_url, depth_url);
  pnh.param("rgb_camera_name", rgb_name, rgb_name);
  pnh.param("depth_camera_name", depth_name, depth_name);

  for (const std::string& fixed : settings_.sanitise()) NODELET_WARN("%s", fixed.c_str());
  if (!(min_rate_ < max_rate_)) {
    NODELET_WARN("diagnostics/min_rate %.1f Hz is not below diagnostics/max_rate %.1f Hz: using 27..33 Hz", min_rate_,
                 max_rate_);
    min_rate_ = 27.0;
    max_rate_ = 33.0;
  }
  if (!settings_.registration && !depth_url.empty() && rgb_url == depth_url)
    NODELET_WARN(
        "rgb_camera_info_url and depth_camera_info_url are the same file, but without registration the "
        "depth camera is a different camera");

  // Before the publishers, whose subscriber callbacks wake it; its thread starts at the end of onInit.
  driver::DeviceHooks hooks;
  hooks.wanted = [this] { return wanted(); };
  hooks.host_time = [this] { return (ros::Time::now() - ros::Duration(time_offset_)).toSec(); };
  hooks.on_pair = [this](driver::DevicePair& pair) { publishPair(pair); };
  hooks.log = [this](driver::LogLevel level, const std::string& text) { log(level, text); };
  device_.reset(new driver::KinectDevice(settings_, std::move(hooks)));

  // One manager per camera namespace: each offers camera/<ns>/set_camera_info. The URLs load lazily, in the
  // device thread (getCameraInfo), so a slow package:// lookup never holds up onInit.
  rgb_info_manager_.reset(
      new camera_info_manager::CameraInfoManager(ros::NodeHandle(nh, "camera/rgb"), rgb_name, rgb_url));
  depth_info_manager_.reset(
      new camera_info_manager::CameraInfoManager(ros::NodeHandle(nh, "camera/depth"), depth_name, depth_url));

  it_.reset(new image_transport::ImageTransport(nh));
  auto image_cb = [this](const image_transport::SingleSubscriberPublisher&) { device_->wake(); };
  auto info_cb = [this](const ros::SingleSubscriberPublisher&) { device_->wake(); };
  rgb_pub_ = it_->advertiseCamera("camera/rgb/image_raw", 1, image_cb, image_cb, info_cb, info_cb);
  depth_registered_pub_ =
      it_->advertiseCamera("camera/depth_registered/image_raw", 1, image_cb, image_cb, info_cb, info_cb);
  depth_pub_ = it_->advertiseCamera("camera/depth/image_raw", 1, image_cb, image_cb, info_cb, info_cb);

  updater_.reset(new diagnostic_updater::Updater(nh, pnh, getName()));
  updater_->setHardwareID("none");
  updater_->add("Kinect device", this, &KinectDriverNodelet::diagnose);
  rgb_diagnostic_.reset(new diagnostic_updater::TopicDiagnostic(
      rgb_pub_.getTopic(), *updater_, diagnostic_updater::FrequencyStatusParam(&min_rate_, &max_rate_, 0.1, 10),
      diagnostic_updater::TimeStampStatusParam(-1.0, 0.5)));
  depth_diagnostic_.reset(
      new diagnostic_updater::TopicDiagnostic(depth_registered_pub_.getTopic(), *updater_,
                                              diagnostic_updater::FrequencyStatusParam(&min_rate_, &max_rate_, 0.1, 10),
                                              diagnostic_updater::TimeStampStatusParam(-1.0, 0.5)));
  // A wall timer fires with sim time too; the updater publishes at most once per diagnostic_period.
  diagnostics_timer_ =
      nh.createWallTimer(ros::WallDuration(0.5), [this](const ros::WallTimerEvent&) { updater_->update(); });

  NODELET_INFO(
      "Kinect on OpenNI2, device %s, %dx%d at %d Hz, registration %s; publishes (while subscribed) %s + "
      "%s (rgb8, %s), %s + %s (16UC1 mm, %s)%s; pair_tolerance %.4f s, time_offset %.4f s, retry_period "
      "%.1f s, frame_timeout %.1f s; camera_info from %s / %s (else from the field of view)",
      settings_.uri.empty() ? "first found" : settings_.uri.c_str(), kWidth, kHeight, kFps,
      settings_.registration ? "depth to colour" : "off", rgb_pub_.getTopic().c_str(), rgb_pub_.getInfoTopic().c_str(),
      rgb_frame_id_.c_str(), depth_registered_pub_.getTopic().c_str(), depth_registered_pub_.getInfoTopic().c_str(),
      rgb_frame_id_.c_str(), (" or, unregistered, " + depth_pub_.getTopic() + " (" + depth_frame_id_ + ")").c_str(),
      settings_.pair_tolerance, time_offset_, settings_.retry_period, settings_.frame_timeout,
      rgb_url.empty() ? "(no rgb url)" : rgb_url.c_str(), depth_url.empty() ? "(no depth url)" : depth_url.c_str());

  device_->start();
}

bool KinectDriverNodelet::wanted() const {
  return rgb_pub_.getNumSubscribers() > 0 || depth_registered_pub_.getNumSubscribers() > 0 ||
         depth_pub_.getNumSubscribers() > 0;
}

void KinectDriverNodelet::log(driver::LogLevel level, const std::string& text) {
  // KinectDevice throttles its repeated messages itself.
  switch (level) {
    case driver::LogLevel::kInfo:
      NODELET_INFO("%s", text.c_str());
      break;
    case driver::LogLevel::kWarn:
      NODELET_WARN("%s", text.c_str());
      break;
    case driver::LogLevel::kError:
      NODELET_ERROR("%s", text.c_str());
      break;
  }
}

sensor_msgs::CameraInfoPtr KinectDriverNodelet::cameraInfo(camera_info_manager::CameraInfoManager& manager, double hfov,
                                                           double vfov, const std::string& frame_id, bool& warned) {
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  if (manager.isCalibrated()) {
    *info = manager.getCameraInfo();
    if (info->width == static_cast<unsigned>(kWidth) && info->height == static_cast<unsigned>(kHeight)) {
      info->header.frame_id = frame_id;
      return info;
    }
    if (!warned)
      NODELET_WARN("the calibration is for %ux%u, the images are %dx%d: using intrinsics from the field of view",
                   info->width, info->height, kWidth, kHeight);
    warned = true;
    *info = sensor_msgs::CameraInfo();
  }
  const driver::Intrinsics k = driver::intrinsicsFromFov(kWidth, kHeight, hfov, vfov);
  CameraModel camera;  // undistorted
  camera.width = kWidth;
  camera.height = kHeight;
  camera.fx = k.fx;
  camera.fy = k.fy;
  camera.cx = k.cx;
  camera.cy = k.cy;
  convert::modelToCameraInfo(camera, *info);
  info->header.frame_id = frame_id;
  return info;
}

sensor_msgs::ImagePtr KinectDriverNodelet::image(std::vector<uint8_t>&& data, const std::string& encoding,
                                                 const ros::Time& stamp, const std::string& frame_id) {
  auto image = boost::make_shared<sensor_msgs::Image>();
  const std::string bad = convert::packedToImage(std::move(data), kWidth, kHeight, encoding, *image);
  if (!bad.empty()) throw std::runtime_error("building the " + encoding + " image: " + bad);  // a bug, not input
  image->header.stamp = stamp;
  image->header.frame_id = frame_id;
  return image;
}

void KinectDriverNodelet::publishPair(driver::DevicePair& pair) {
  const ros::Time stamp(pair.colour.host_time);
  // Registered depth is in the colour camera's geometry, so it shares its frame and its intrinsics.
  const std::string& depth_frame = pair.registered ? rgb_frame_id_ : depth_frame_id_;
  sensor_msgs::ImagePtr rgb =
      image(std::move(pair.colour.data), sensor_msgs::image_encodings::RGB8, stamp, rgb_frame_id_);
  sensor_msgs::ImagePtr depth =
      image(std::move(pair.depth.data), sensor_msgs::image_encodings::TYPE_16UC1, stamp, depth_frame);
  sensor_msgs::CameraInfoPtr rgb_info =
      cameraInfo(*rgb_info_manager_, pair.colour_hfov, pair.colour_vfov, rgb_frame_id_, rgb_info_warned_);
  rgb_info->header.stamp = stamp;
  sensor_msgs::CameraInfoPtr depth_info =
      pair.registered
          ? boost::make_shared<sensor_msgs::CameraInfo>(*rgb_info)
          : cameraInfo(*depth_info_manager_, pair.depth_hfov, pair.depth_vfov, depth_frame_id_, depth_info_warned_);
  depth_info->header.stamp = stamp;
  // Shared pointers, never modified after this: zero-copy for subscribers in this manager.
  rgb_pub_.publish(rgb, rgb_info);
  (pair.registered ? depth_registered_pub_ : depth_pub_).publish(depth, depth_info);
  rgb_diagnostic_->tick(stamp);
  depth_diagnostic_->tick(stamp);
}

void KinectDriverNodelet::diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
  const driver::DeviceStatus st = device_->status();
  const driver::CostStats::Snapshot cost = device_->cost();
  // Set here, in the diagnostics thread, which is the one that reads it.
  updater_->setHardwareID(st.uri.empty() ? "none" : st.uri);
  const std::pair<int, std::string> summary = driver::summarise(st, settings_.registration);
  s.summary(static_cast<unsigned char>(summary.first), summary.second);
  s.add("device", st.name);
  s.add("uri", st.uri);
  s.add("depth registered to colour", st.registered);
  s.add("pairs published", st.paired);
  s.add("dropped frames", st.unpaired + st.index_gaps);
  s.add("unpaired frames", st.unpaired);
  s.add("device frame index gaps", st.index_gaps);
  s.add("corrupt frames", st.corrupt);
  s.add("reconnects", st.reconnects);
  s.addf("depth - colour arrival [ms]", "%.2f", 1e3 * st.pair_offset);
  s.addf("cost per pair mean [ms]", "%.3f", cost.mean_ms);
  s.addf("cost per pair max [ms]", "%.3f", cost.max_ms);
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::KinectDriverNodelet, nodelet::Nodelet)
