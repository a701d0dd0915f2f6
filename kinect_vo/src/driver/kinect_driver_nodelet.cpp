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
// thread: onInit returns at once; no device, an unplug or a silent device lead to a throttled message and
// retries until the device is back.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <OpenNI.h>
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

#include "kinect_vo/driver/frame_pairing.h"

namespace kinect_vo {

namespace {

constexpr int kWidth = 640, kHeight = 480, kFps = 30;  // [px], [px], [Hz]

using SteadyClock = std::chrono::steady_clock;

double msSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

/// OpenNI's extended error as one line (it comes with tabs and newlines).
std::string openniError() {
  std::string text = openni::OpenNI::getExtendedError(), line;
  for (char c : text) {
    if (c == '\n' || c == '\t' || c == '\r') c = ' ';
    if (c == ' ' && (line.empty() || line.back() == ' ')) continue;
    line += c;
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  return line.empty() ? "no details" : line;
}

std::string strip(std::string frame_id) {
  while (!frame_id.empty() && frame_id[0] == '/') frame_id.erase(0, 1);
  return frame_id;
}

}  // namespace

class KinectDriverNodelet : public nodelet::Nodelet,
                            private openni::OpenNI::DeviceConnectedListener,
                            private openni::OpenNI::DeviceDisconnectedListener {
 public:
  ~KinectDriverNodelet() override;

 private:
  /// A frame copied out of OpenNI into the message it will be published as, waiting for its partner.
  struct PendingImage {
    sensor_msgs::ImagePtr image;
    double cost_ms = 0.0;    ///< time spent on it so far [ms]
    double host_time = 0.0;  ///< when it was read, minus time_offset [s]: the pair's stamp
  };
  using Pairer = driver::FramePairer<PendingImage>;

  /// What the device thread reports to the diagnostics (guarded by status_mutex_).
  struct Status {
    std::string state = "starting";
    std::string uri, name;
    std::string problem;  // why there is no device, or the last device error
    bool registered = false;
    std::uint64_t paired = 0, unpaired = 0, index_gaps = 0, corrupt = 0, reconnects = 0;
    double pair_offset = 0.0;  // learned depth - colour time (device timestamps) [s]
  };

  void onInit() override;
  void run();
  bool initializeOpenNI();
  bool openDevice();
  bool configureStream(openni::VideoStream& stream, openni::SensorType type, openni::PixelFormat format,
                       const char* what);
  void closeDevice();
  bool startStreams();
  void stopStreams();
  void handleFrame(driver::StreamKind kind, openni::VideoStream& stream);
  void publishPair(Pairer::Pair& pair, driver::StreamKind completed_by, SteadyClock::time_point started);
  sensor_msgs::CameraInfoPtr cameraInfo(camera_info_manager::CameraInfoManager& manager, double hfov, double vfov,
                                        const std::string& frame_id, bool& warned);
  bool wanted() const;
  void wake();
  void waitFor(double seconds);
  void setState(const std::string& state, const std::string& problem = "");
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void onDeviceConnected(const openni::DeviceInfo* info) override;
  void onDeviceDisconnected(const openni::DeviceInfo* info) override;

  // Parameters.
  std::string device_uri_;
  std::string rgb_frame_id_ = "camera_rgb_optical_frame", depth_frame_id_ = "camera_depth_optical_frame";
  bool registration_ = true;
  double pair_tolerance_ = 1.0 / 60.0;  // [s]
  double time_offset_ = 0.0;            // [s]
  double retry_period_ = 1.0;           // [s]
  double frame_timeout_ = 2.0;          // [s]
  double min_rate_ = 27.0, max_rate_ = 33.0;  // [Hz]

  // ROS side (thread-safe to use from the device thread).
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::CameraPublisher rgb_pub_, depth_registered_pub_, depth_pub_;
  std::unique_ptr<camera_info_manager::CameraInfoManager> rgb_info_manager_, depth_info_manager_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<diagnostic_updater::TopicDiagnostic> rgb_diagnostic_, depth_diagnostic_;
  ros::WallTimer diagnostics_timer_;

  // Device thread only.
  bool openni_ready_ = false, streaming_ = false, registered_ = false;
  bool rgb_info_warned_ = false, depth_info_warned_ = false;
  openni::Device device_;
  openni::VideoStream depth_stream_, colour_stream_;
  double depth_hfov_ = 0.0, depth_vfov_ = 0.0, colour_hfov_ = 0.0, colour_vfov_ = 0.0;  // [rad]
  Pairer pairer_;
  driver::FrameIndexGaps depth_gaps_, colour_gaps_;
  // Last device timestamp per stream [s] (depth, colour), and whether they advance (else pair by host time).
  double last_device_time_[2] = {-1.0, -1.0};
  bool pair_by_device_time_ = true;
  SteadyClock::time_point last_frame_;

  // Shared between threads.
  std::thread device_thread_;
  std::atomic<bool> stop_{false}, device_lost_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  bool woken_ = false;
  mutable std::mutex status_mutex_;
  Status status_;
  std::string open_uri_;  // guarded by status_mutex_: the device the listeners watch
  driver::CostStats cost_;
};

KinectDriverNodelet::~KinectDriverNodelet() {
  diagnostics_timer_.stop();
  stop_ = true;
  wake();
  if (device_thread_.joinable()) device_thread_.join();
  const auto cost = cost_.snapshot();
  std::lock_guard<std::mutex> lock(status_mutex_);
  NODELET_INFO("stopped: %lu pairs published, per-pair cost mean %.3f ms max %.3f ms, dropped %lu (unpaired %lu, "
               "device index gaps %lu), corrupt %lu, reconnects %lu",
               static_cast<unsigned long>(status_.paired), cost.mean_ms, cost.max_ms,
               static_cast<unsigned long>(status_.unpaired + status_.index_gaps),
               static_cast<unsigned long>(status_.unpaired), static_cast<unsigned long>(status_.index_gaps),
               static_cast<unsigned long>(status_.corrupt), static_cast<unsigned long>(status_.reconnects));
}

void KinectDriverNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.param("device_uri", device_uri_, device_uri_);
  pnh.param("rgb_frame_id", rgb_frame_id_, rgb_frame_id_);
  pnh.param("depth_frame_id", depth_frame_id_, depth_frame_id_);
  rgb_frame_id_ = strip(rgb_frame_id_);
  depth_frame_id_ = strip(depth_frame_id_);
  pnh.param("registration", registration_, registration_);
  pnh.param("pair_tolerance", pair_tolerance_, pair_tolerance_);
  pnh.param("time_offset", time_offset_, time_offset_);
  pnh.param("retry_period", retry_period_, retry_period_);
  pnh.param("frame_timeout", frame_timeout_, frame_timeout_);
  pnh.param("diagnostics/min_rate", min_rate_, min_rate_);
  pnh.param("diagnostics/max_rate", max_rate_, max_rate_);
  std::string rgb_url, depth_url, rgb_name = "kinect_rgb", depth_name = "kinect_depth";
  pnh.param("rgb_camera_info_url", rgb_url, rgb_url);
  pnh.param("depth_camera_info_url", depth_url, depth_url);
  pnh.param("rgb_camera_name", rgb_name, rgb_name);
  pnh.param("depth_camera_name", depth_name, depth_name);

  if (!(pair_tolerance_ > 0.0 && pair_tolerance_ < 1.0 / kFps)) {
    NODELET_WARN("pair_tolerance %.4f s must be in (0, %.4f) s (under a frame period): using 1/60 s",
                 pair_tolerance_, 1.0 / kFps);
    pair_tolerance_ = 1.0 / 60.0;
  }
  if (!(retry_period_ >= 0.1)) {
    NODELET_WARN("retry_period %.3f s is below 0.1 s: using 1 s", retry_period_);
    retry_period_ = 1.0;
  }
  if (!(frame_timeout_ > 3.0 / kFps)) {
    NODELET_WARN("frame_timeout %.3f s is under three frame periods: using 2 s", frame_timeout_);
    frame_timeout_ = 2.0;
  }
  if (!(min_rate_ < max_rate_)) {
    NODELET_WARN("diagnostics/min_rate %.1f Hz is not below diagnostics/max_rate %.1f Hz: using 27..33 Hz",
                 min_rate_, max_rate_);
    min_rate_ = 27.0;
    max_rate_ = 33.0;
  }
  if (!registration_ && !depth_url.empty() && rgb_url == depth_url)
    NODELET_WARN("rgb_camera_info_url and depth_camera_info_url are the same file, but without registration the "
                 "depth camera is a different camera");
  pairer_ = Pairer(pair_tolerance_);

  // One manager per camera namespace: each offers camera/<ns>/set_camera_info. The URLs load lazily, in the
  // device thread (getCameraInfo), so a slow package:// lookup never holds up onInit.
  rgb_info_manager_.reset(
      new camera_info_manager::CameraInfoManager(ros::NodeHandle(nh, "camera/rgb"), rgb_name, rgb_url));
  depth_info_manager_.reset(
      new camera_info_manager::CameraInfoManager(ros::NodeHandle(nh, "camera/depth"), depth_name, depth_url));

  it_.reset(new image_transport::ImageTransport(nh));
  auto image_cb = [this](const image_transport::SingleSubscriberPublisher&) { wake(); };
  auto info_cb = [this](const ros::SingleSubscriberPublisher&) { wake(); };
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
  depth_diagnostic_.reset(new diagnostic_updater::TopicDiagnostic(
      depth_registered_pub_.getTopic(), *updater_,
      diagnostic_updater::FrequencyStatusParam(&min_rate_, &max_rate_, 0.1, 10),
      diagnostic_updater::TimeStampStatusParam(-1.0, 0.5)));
  // A wall timer fires with sim time too; the updater publishes at most once per diagnostic_period.
  diagnostics_timer_ = nh.createWallTimer(ros::WallDuration(0.5), [this](const ros::WallTimerEvent&) { updater_->update(); });

  NODELET_INFO("Kinect on OpenNI2, device %s, %dx%d at %d Hz, registration %s; publishes (while subscribed) %s + "
               "%s (rgb8, %s), %s + %s (16UC1 mm, %s)%s; pair_tolerance %.4f s, time_offset %.4f s, retry_period "
               "%.1f s, frame_timeout %.1f s; camera_info from %s / %s (else from the field of view)",
               device_uri_.empty() ? "first found" : device_uri_.c_str(), kWidth, kHeight, kFps,
               registration_ ? "depth to colour" : "off", rgb_pub_.getTopic().c_str(),
               rgb_pub_.getInfoTopic().c_str(), rgb_frame_id_.c_str(), depth_registered_pub_.getTopic().c_str(),
               depth_registered_pub_.getInfoTopic().c_str(), rgb_frame_id_.c_str(),
               (" or, unregistered, " + depth_pub_.getTopic() + " (" + depth_frame_id_ + ")").c_str(),
               pair_tolerance_, time_offset_, retry_period_, frame_timeout_,
               rgb_url.empty() ? "(no rgb url)" : rgb_url.c_str(), depth_url.empty() ? "(no depth url)" : depth_url.c_str());

  device_thread_ = std::thread(&KinectDriverNodelet::run, this);
}

bool KinectDriverNodelet::wanted() const {
  return rgb_pub_.getNumSubscribers() > 0 || depth_registered_pub_.getNumSubscribers() > 0 ||
         depth_pub_.getNumSubscribers() > 0;
}

void KinectDriverNodelet::wake() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    woken_ = true;
  }
  wake_cv_.notify_all();
}

void KinectDriverNodelet::waitFor(double seconds) {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return woken_ || stop_.load(); });
  woken_ = false;
}

void KinectDriverNodelet::setState(const std::string& state, const std::string& problem) {
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.state = state;
  status_.problem = problem;
}

void KinectDriverNodelet::onDeviceConnected(const openni::DeviceInfo*) { wake(); }

void KinectDriverNodelet::onDeviceDisconnected(const openni::DeviceInfo* info) {
  // Runs in OpenNI's thread: nothing may escape into it.
  try {
    {
      std::lock_guard<std::mutex> lock(status_mutex_);
      if (open_uri_.empty() || !info || !info->getUri() || open_uri_ != info->getUri()) return;
    }
    device_lost_ = true;
    wake();
  } catch (...) {
    device_lost_ = true;  // the safe guess: reopen
  }
}

namespace {

// What the exception being handled says (inside a catch block only).
std::string currentExceptionText() {
  try {
    throw;
  } catch (const std::exception& ex) {
    return ex.what();
  } catch (...) {
    return "unknown exception";
  }
}

}  // namespace

void KinectDriverNodelet::run() {
  while (!stop_) {
   // The device thread is ours: an exception leaving it would end the manager (and everything in it), so a
   // failing iteration closes the device and starts over like a reconnect.
   try {
    if (!openni_ready_ && !initializeOpenNI()) {
      waitFor(retry_period_);
      continue;
    }
    if (!device_.isValid() && !openDevice()) {
      waitFor(retry_period_);
      continue;
    }
    if (device_lost_) {
      NODELET_WARN("Kinect %s was unplugged: reconnecting when it is back", device_.getDeviceInfo().getUri());
      closeDevice();
      setState("no device", "unplugged");
      std::lock_guard<std::mutex> lock(status_mutex_);
      ++status_.reconnects;
      continue;
    }
    const bool want = wanted();
    if (want && !streaming_ && !startStreams()) {
      closeDevice();
      waitFor(retry_period_);
      continue;
    }
    if (!want && streaming_) stopStreams();
    if (!streaming_) {
      waitFor(0.5);  // woken at once by a new subscriber or a hot-plug event
      continue;
    }
    openni::VideoStream* streams[] = {&depth_stream_, &colour_stream_};
    int ready = -1;
    if (openni::OpenNI::waitForAnyStream(streams, 2, &ready, 100) != openni::STATUS_OK || ready < 0) {
      if (msSince(last_frame_) > 1e3 * frame_timeout_) {
        NODELET_WARN("no frame from the Kinect for %.1f s: closing it and reconnecting", frame_timeout_);
        closeDevice();
        char why[64];
        std::snprintf(why, sizeof(why), "no frame for %.1f s", frame_timeout_);
        setState("no device", why);
        std::lock_guard<std::mutex> lock(status_mutex_);
        ++status_.reconnects;
      }
      continue;
    }
    handleFrame(ready == 0 ? driver::StreamKind::kDepth : driver::StreamKind::kColour, *streams[ready]);
   } catch (...) {
    const std::string what = currentExceptionText();
    NODELET_ERROR_THROTTLE(5.0, "device thread: %s; closing the device and reconnecting", what.c_str());
    try {
      closeDevice();
      setState("no device", "failure: " + what);
    } catch (...) {
    }
    waitFor(retry_period_);
   }
  }
  try {
    closeDevice();
  } catch (...) {
    NODELET_ERROR("closing the device failed: %s", currentExceptionText().c_str());
  }
  if (openni_ready_) {
    openni::OpenNI::removeDeviceConnectedListener(this);
    openni::OpenNI::removeDeviceDisconnectedListener(this);
    openni::OpenNI::shutdown();
    openni_ready_ = false;
  }
}

bool KinectDriverNodelet::initializeOpenNI() {
  if (openni::OpenNI::initialize() != openni::STATUS_OK) {
    const std::string why = openniError();
    // A failed initialize still counts as one: undo it, or the next call would report success with no drivers.
    openni::OpenNI::shutdown();
    setState("no OpenNI2 driver", why);
    NODELET_ERROR_THROTTLE(10.0, "OpenNI2 found no usable device driver (%s): the Kinect needs libFreenectDriver.so.0 "
                                 "in OpenNI2's Drivers folder (kinect_vo/scripts/setup_real_kinect.sh); retrying "
                                 "every %.1f s",
                           why.c_str(), retry_period_);
    return false;
  }
  openni::OpenNI::addDeviceConnectedListener(this);
  openni::OpenNI::addDeviceDisconnectedListener(this);
  openni_ready_ = true;
  return true;
}

bool KinectDriverNodelet::configureStream(openni::VideoStream& stream, openni::SensorType type,
                                          openni::PixelFormat format, const char* what) {
  if (stream.create(device_, type) != openni::STATUS_OK) {
    setState("device error", std::string("cannot create the ") + what + " stream: " + openniError());
    NODELET_ERROR_THROTTLE(10.0, "cannot create the Kinect's %s stream: %s", what, openniError().c_str());
    return false;
  }
  const openni::SensorInfo& info = stream.getSensorInfo();
  const openni::Array<openni::VideoMode>& modes = info.getSupportedVideoModes();
  for (int i = 0; i < modes.getSize(); ++i) {
    const openni::VideoMode& m = modes[i];
    if (m.getPixelFormat() == format && m.getResolutionX() == kWidth && m.getResolutionY() == kHeight &&
        m.getFps() == kFps) {
      if (stream.setVideoMode(m) != openni::STATUS_OK) break;
      if (stream.isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) stream.setMirroringEnabled(false);
      return true;
    }
  }
  setState("device error", std::string("the ") + what + " stream offers no " + std::to_string(kWidth) + "x" +
                               std::to_string(kHeight) + " at " + std::to_string(kFps) + " Hz mode");
  NODELET_ERROR_THROTTLE(10.0, "the Kinect's %s stream cannot run %dx%d at %d Hz (%s)", what, kWidth, kHeight, kFps,
                         openniError().c_str());
  return false;
}

bool KinectDriverNodelet::openDevice() {
  const char* uri = device_uri_.empty() ? openni::ANY_DEVICE : device_uri_.c_str();
  if (device_.open(uri) != openni::STATUS_OK) {
    const std::string why = openniError();
    setState("no device", why);
    NODELET_WARN_THROTTLE(10.0, "no Kinect %s%s(%s): is it plugged in and powered, is the udev rule installed "
                                "(launch/udev/), and is libFreenectDriver.so.0 installed "
                                "(kinect_vo/scripts/setup_real_kinect.sh)? Retrying every %.1f s",
                          device_uri_.empty() ? "" : "at ", device_uri_.empty() ? "" : (device_uri_ + " ").c_str(),
                          why.c_str(), retry_period_);
    return false;
  }
  device_lost_ = false;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    open_uri_ = device_.getDeviceInfo().getUri();
  }
  if (!configureStream(depth_stream_, openni::SENSOR_DEPTH, openni::PIXEL_FORMAT_DEPTH_1_MM, "depth") ||
      !configureStream(colour_stream_, openni::SENSOR_COLOR, openni::PIXEL_FORMAT_RGB888, "colour")) {
    closeDevice();
    return false;
  }
  depth_hfov_ = depth_stream_.getHorizontalFieldOfView();
  depth_vfov_ = depth_stream_.getVerticalFieldOfView();
  colour_hfov_ = colour_stream_.getHorizontalFieldOfView();
  colour_vfov_ = colour_stream_.getVerticalFieldOfView();
  registered_ = registration_ &&
                device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) &&
                device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  if (registration_ && !registered_)
    NODELET_WARN("the Kinect does not register depth to colour: depth goes to %s in %s, not to %s",
                 depth_pub_.getTopic().c_str(), depth_frame_id_.c_str(), depth_registered_pub_.getTopic().c_str());
  const openni::DeviceInfo& info = device_.getDeviceInfo();
  NODELET_INFO("opened %s %s (%s); depth registered to colour: %s", info.getVendor(), info.getName(), info.getUri(),
               registered_ ? "yes" : "no");
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.uri = info.getUri();
    status_.name = std::string(info.getVendor()) + " " + info.getName();
    status_.registered = registered_;
  }
  setState("connected");
  return true;
}

void KinectDriverNodelet::closeDevice() {
  stopStreams();
  depth_stream_.destroy();
  colour_stream_.destroy();
  if (device_.isValid()) device_.close();
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    open_uri_.clear();
  }
  device_lost_ = false;
}

bool KinectDriverNodelet::startStreams() {
  if (colour_stream_.start() != openni::STATUS_OK || depth_stream_.start() != openni::STATUS_OK) {
    setState("device error", std::string("cannot start the streams: ") + openniError());
    NODELET_ERROR_THROTTLE(10.0, "cannot start the Kinect's streams: %s", openniError().c_str());
    return false;
  }
  std::lock_guard<std::mutex> lock(status_mutex_);
  streaming_ = true;
  last_frame_ = SteadyClock::now();
  depth_gaps_.reset();
  colour_gaps_.reset();
  status_.state = "streaming";
  status_.problem.clear();
  return true;
}

void KinectDriverNodelet::stopStreams() {
  if (!streaming_) return;
  depth_stream_.stop();
  colour_stream_.stop();
  pairer_.reset();
  last_device_time_[0] = last_device_time_[1] = -1.0;
  pair_by_device_time_ = true;
  streaming_ = false;
  setState("connected, idle (no subscriber)");
}

void KinectDriverNodelet::handleFrame(driver::StreamKind kind, openni::VideoStream& stream) {
  const SteadyClock::time_point started = SteadyClock::now();
  openni::VideoFrameRef frame;
  if (stream.readFrame(&frame) != openni::STATUS_OK || !frame.isValid()) {
    NODELET_WARN_THROTTLE(5.0, "reading a Kinect frame failed: %s", openniError().c_str());
    return;
  }
  const double host_time = (ros::Time::now() - ros::Duration(time_offset_)).toSec();
  const double device_time = frame.getTimestamp() * 1e-6;  // [us] of the device clock
  last_frame_ = started;
  const bool depth = kind == driver::StreamKind::kDepth;
  const std::uint64_t gap = (depth ? depth_gaps_ : colour_gaps_).add(frame.getFrameIndex());

  const openni::VideoMode mode = frame.getVideoMode();
  driver::FrameGeometry geometry{frame.getWidth(), frame.getHeight(), frame.getStrideInBytes(), frame.getDataSize(),
                                 static_cast<int>(mode.getPixelFormat())};
  const int bpp = depth ? 2 : 3;
  const std::string bad = driver::checkFrameGeometry(
      geometry, kWidth, kHeight, bpp,
      depth ? static_cast<int>(openni::PIXEL_FORMAT_DEPTH_1_MM) : static_cast<int>(openni::PIXEL_FORMAT_RGB888));
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.index_gaps += gap;
    if (!bad.empty()) ++status_.corrupt;
  }
  if (!bad.empty()) {
    NODELET_WARN_THROTTLE(5.0, "dropped a corrupt %s frame from the Kinect: %s", depth ? "depth" : "colour",
                          bad.c_str());
    return;
  }

  PendingImage pending;
  pending.image = boost::make_shared<sensor_msgs::Image>();
  sensor_msgs::Image& image = *pending.image;
  image.width = kWidth;
  image.height = kHeight;
  image.encoding = depth ? sensor_msgs::image_encodings::TYPE_16UC1 : sensor_msgs::image_encodings::RGB8;
  image.is_bigendian = 0;
  image.step = kWidth * bpp;
  const auto* data = static_cast<const std::uint8_t*>(frame.getData());
  image.data.assign(data, data + static_cast<std::size_t>(image.step) * kHeight);  // one copy, no zero-fill
  frame.release();  // back to OpenNI at once
  pending.cost_ms = msSince(started);
  pending.host_time = host_time;

  double& last_device_time = last_device_time_[depth ? 0 : 1];
  if (pair_by_device_time_ && last_device_time >= 0.0 && !(device_time > last_device_time)) {
    pair_by_device_time_ = false;
    pairer_.reset();
    NODELET_WARN("the Kinect's %s timestamps do not advance (%.6f s after %.6f s): pairing by host arrival time "
                 "until the streams restart", depth ? "depth" : "colour", device_time, last_device_time);
  }
  last_device_time = device_time;
  auto pair = pairer_.add(kind, std::move(pending), pair_by_device_time_ ? device_time : host_time);
  if (pair) publishPair(*pair, kind, started);
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.paired = pairer_.paired();
  status_.unpaired = pairer_.dropped();
  status_.pair_offset = pairer_.offset();
}

sensor_msgs::CameraInfoPtr KinectDriverNodelet::cameraInfo(camera_info_manager::CameraInfoManager& manager,
                                                           double hfov, double vfov, const std::string& frame_id,
                                                           bool& warned) {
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
  info->header.frame_id = frame_id;
  info->width = kWidth;
  info->height = kHeight;
  info->distortion_model = "plumb_bob";
  info->D.assign(5, 0.0);
  info->K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
  info->R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info->P = {k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

void KinectDriverNodelet::publishPair(Pairer::Pair& pair, driver::StreamKind completed_by,
                                      SteadyClock::time_point started) {
  const ros::Time stamp(pair.colour.host_time);
  sensor_msgs::ImagePtr rgb = pair.colour.image, depth = pair.depth.image;
  rgb->header.stamp = stamp;
  rgb->header.frame_id = rgb_frame_id_;
  depth->header.stamp = stamp;
  // Registered depth is in the colour camera's geometry, so it shares its frame and its intrinsics.
  depth->header.frame_id = registered_ ? rgb_frame_id_ : depth_frame_id_;
  sensor_msgs::CameraInfoPtr rgb_info =
      cameraInfo(*rgb_info_manager_, colour_hfov_, colour_vfov_, rgb_frame_id_, rgb_info_warned_);
  rgb_info->header.stamp = stamp;
  sensor_msgs::CameraInfoPtr depth_info;
  if (registered_) {
    depth_info = boost::make_shared<sensor_msgs::CameraInfo>(*rgb_info);
  } else {
    depth_info = cameraInfo(*depth_info_manager_, depth_hfov_, depth_vfov_, depth_frame_id_, depth_info_warned_);
    depth_info->header.stamp = stamp;
  }
  // Shared pointers, never modified after this: zero-copy for subscribers in this manager.
  rgb_pub_.publish(rgb, rgb_info);
  (registered_ ? depth_registered_pub_ : depth_pub_).publish(depth, depth_info);
  rgb_diagnostic_->tick(stamp);
  depth_diagnostic_->tick(stamp);
  // The pair's cost: the waiting frame's copy, plus this frame's read, copy and the publishing.
  const double waiting_ms = completed_by == driver::StreamKind::kDepth ? pair.colour.cost_ms : pair.depth.cost_ms;
  cost_.add(waiting_ms + msSince(started));
}

void KinectDriverNodelet::diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
  Status st;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    st = status_;
  }
  const auto cost = cost_.snapshot();
  // Set here, in the diagnostics thread, which is the one that reads it.
  updater_->setHardwareID(st.uri.empty() ? "none" : st.uri);
  using diagnostic_msgs::DiagnosticStatus;
  if (st.state == "streaming")
    s.summary(st.registered || !registration_ ? DiagnosticStatus::OK : DiagnosticStatus::WARN,
              st.registered || !registration_ ? "streaming" : "streaming, depth NOT registered to colour");
  else if (st.state.rfind("connected", 0) == 0)
    s.summary(DiagnosticStatus::OK, st.state);
  else
    s.summaryf(DiagnosticStatus::ERROR, "%s%s%s", st.state.c_str(), st.problem.empty() ? "" : ": ",
               st.problem.c_str());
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
