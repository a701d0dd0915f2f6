#include "kinect_vo/driver/kinect_device.h"

#include <cstdarg>
#include <cstdio>
#include <exception>
#include <utility>

namespace kinect_vo {
namespace driver {

namespace {

using SteadyClock = std::chrono::steady_clock;

double msSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

std::string openniError() { return oneLine(openni::OpenNI::getExtendedError()); }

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

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...) {
  char line[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(line, sizeof(line), fmt, args);
  va_end(args);
  return line;
}

}  // namespace

KinectDevice::KinectDevice(DeviceSettings settings, DeviceHooks hooks)
    : settings_(std::move(settings)), hooks_(std::move(hooks)), pairer_(settings_.pair_tolerance) {}

void KinectDevice::start() { thread_ = std::thread(&KinectDevice::run, this); }

void KinectDevice::stop() {
  stop_ = true;
  wake();
  if (thread_.joinable()) thread_.join();
}

void KinectDevice::wake() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    woken_ = true;
  }
  wake_cv_.notify_all();
}

DeviceStatus KinectDevice::status() const {
  std::lock_guard<std::mutex> lock(status_mutex_);
  return status_;
}

void KinectDevice::waitFor(double seconds) {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_cv_.wait_for(lock, std::chrono::duration<double>(seconds), [this] { return woken_ || stop_.load(); });
  woken_ = false;
}

void KinectDevice::setState(const std::string& state, const std::string& problem) {
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.state = state;
  status_.problem = problem;
}

void KinectDevice::log(LogLevel level, const std::string& text, const char* key, double every) {
  if (key) {
    const SteadyClock::time_point now = SteadyClock::now();
    auto last = last_logged_.find(key);
    if (last != last_logged_.end() && now - last->second < std::chrono::duration<double>(every)) return;
    last_logged_[key] = now;
  }
  if (hooks_.log) hooks_.log(level, text);
}

void KinectDevice::onDeviceConnected(const openni::DeviceInfo*) { wake(); }

void KinectDevice::onDeviceDisconnected(const openni::DeviceInfo* info) {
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

void KinectDevice::run() {
  while (!stop_) {
    // The device thread is ours: an exception leaving it would end the process (a nodelet manager and everything
    // in it), so a failing iteration closes the device and starts over like a reconnect.
    try {
      step();
    } catch (...) {
      const std::string what = currentExceptionText();
      log(LogLevel::kError, "device thread: " + what + "; closing the device and reconnecting", "thread", 5.0);
      try {
        closeDevice();
        setState("no device", "failure: " + what);
      } catch (...) {
      }
      waitFor(settings_.retry_period);
    }
  }
  try {
    closeDevice();
  } catch (...) {
    log(LogLevel::kError, "closing the device failed: " + currentExceptionText());
  }
  if (openni_ready_) {
    openni::OpenNI::removeDeviceConnectedListener(this);
    openni::OpenNI::removeDeviceDisconnectedListener(this);
    openni::OpenNI::shutdown();
    openni_ready_ = false;
  }
}

void KinectDevice::step() {
  if (!openni_ready_ && !initializeOpenNI()) return waitFor(settings_.retry_period);
  if (!device_.isValid() && !openDevice()) return waitFor(settings_.retry_period);
  if (device_lost_) {
    log(LogLevel::kWarn,
        format("Kinect %s was unplugged: reconnecting when it is back", device_.getDeviceInfo().getUri()));
    closeDevice();
    setState("no device", "unplugged");
    std::lock_guard<std::mutex> lock(status_mutex_);
    ++status_.reconnects;
    return;
  }
  const bool want = hooks_.wanted();
  if (want && !streaming_ && !startStreams()) {
    closeDevice();
    return waitFor(settings_.retry_period);
  }
  if (!want && streaming_) stopStreams();
  if (!streaming_) return waitFor(0.5);  // woken at once by a new subscriber or a hot-plug event
  openni::VideoStream* streams[] = {&depth_stream_, &colour_stream_};
  int ready = -1;
  if (openni::OpenNI::waitForAnyStream(streams, 2, &ready, 100) != openni::STATUS_OK || ready < 0) {
    if (msSince(last_frame_) > 1e3 * settings_.frame_timeout) {
      log(LogLevel::kWarn,
          format("no frame from the Kinect for %.1f s: closing it and reconnecting", settings_.frame_timeout));
      closeDevice();
      setState("no device", format("no frame for %.1f s", settings_.frame_timeout));
      std::lock_guard<std::mutex> lock(status_mutex_);
      ++status_.reconnects;
    }
    return;
  }
  handleFrame(ready == 0 ? StreamKind::kDepth : StreamKind::kColour, *streams[ready]);
}

bool KinectDevice::initializeOpenNI() {
  if (openni::OpenNI::initialize() != openni::STATUS_OK) {
    const std::string why = openniError();
    // A failed initialize still counts as one: undo it, or the next call would report success with no drivers.
    openni::OpenNI::shutdown();
    setState("no OpenNI2 driver", why);
    log(LogLevel::kError,
        format("OpenNI2 found no usable device driver (%s): the Kinect needs libFreenectDriver.so.0 in OpenNI2's "
               "Drivers folder (kinect_vo/scripts/setup_real_kinect.sh); retrying every %.1f s",
               why.c_str(), settings_.retry_period),
        "initialize", 10.0);
    return false;
  }
  openni::OpenNI::addDeviceConnectedListener(this);
  openni::OpenNI::addDeviceDisconnectedListener(this);
  openni_ready_ = true;
  return true;
}

bool KinectDevice::configureStream(openni::VideoStream& stream, openni::SensorType type,
                                   openni::PixelFormat format_wanted, const char* what) {
  if (stream.create(device_, type) != openni::STATUS_OK) {
    setState("device error", std::string("cannot create the ") + what + " stream: " + openniError());
    log(LogLevel::kError, format("cannot create the Kinect's %s stream: %s", what, openniError().c_str()), "create",
        10.0);
    return false;
  }
  const openni::Array<openni::VideoMode>& modes = stream.getSensorInfo().getSupportedVideoModes();
  for (int i = 0; i < modes.getSize(); ++i) {
    const openni::VideoMode& m = modes[i];
    if (m.getPixelFormat() == format_wanted && m.getResolutionX() == kWidth && m.getResolutionY() == kHeight &&
        m.getFps() == kFps) {
      if (stream.setVideoMode(m) != openni::STATUS_OK) break;
      if (stream.isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) stream.setMirroringEnabled(false);
      return true;
    }
  }
  setState("device error", format("the %s stream offers no %dx%d at %d Hz mode", what, kWidth, kHeight, kFps));
  log(LogLevel::kError,
      format("the Kinect's %s stream cannot run %dx%d at %d Hz (%s)", what, kWidth, kHeight, kFps,
             openniError().c_str()),
      "mode", 10.0);
  return false;
}

bool KinectDevice::openDevice() {
  const std::string& uri = settings_.uri;
  if (device_.open(uri.empty() ? openni::ANY_DEVICE : uri.c_str()) != openni::STATUS_OK) {
    const std::string why = openniError();
    setState("no device", why);
    log(LogLevel::kWarn,
        format("no Kinect %s%s(%s): is it plugged in and powered, is the udev rule installed (launch/udev/), and "
               "is libFreenectDriver.so.0 installed (kinect_vo/scripts/setup_real_kinect.sh)? Retrying every %.1f s",
               uri.empty() ? "" : "at ", uri.empty() ? "" : (uri + " ").c_str(), why.c_str(), settings_.retry_period),
        "open", 10.0);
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
  registered_ = settings_.registration &&
                device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) &&
                device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  if (settings_.registration && !registered_)
    log(LogLevel::kWarn,
        "the Kinect does not register depth to colour: depth goes to the unregistered depth topic, "
        "in the depth camera's frame");
  const openni::DeviceInfo& info = device_.getDeviceInfo();
  log(LogLevel::kInfo, format("opened %s %s (%s); depth registered to colour: %s", info.getVendor(), info.getName(),
                              info.getUri(), registered_ ? "yes" : "no"));
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.uri = info.getUri();
    status_.name = std::string(info.getVendor()) + " " + info.getName();
    status_.registered = registered_;
  }
  setState("connected");
  return true;
}

void KinectDevice::closeDevice() {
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

bool KinectDevice::startStreams() {
  if (colour_stream_.start() != openni::STATUS_OK || depth_stream_.start() != openni::STATUS_OK) {
    setState("device error", std::string("cannot start the streams: ") + openniError());
    log(LogLevel::kError, "cannot start the Kinect's streams: " + openniError(), "start", 10.0);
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

void KinectDevice::stopStreams() {
  if (!streaming_) return;
  depth_stream_.stop();
  colour_stream_.stop();
  pairer_.reset();
  last_device_time_[0] = last_device_time_[1] = -1.0;
  pair_by_device_time_ = true;
  streaming_ = false;
  setState("connected, idle (no subscriber)");
}

void KinectDevice::handleFrame(StreamKind kind, openni::VideoStream& stream) {
  const SteadyClock::time_point started = SteadyClock::now();
  openni::VideoFrameRef frame;
  if (stream.readFrame(&frame) != openni::STATUS_OK || !frame.isValid()) {
    log(LogLevel::kWarn, "reading a Kinect frame failed: " + openniError(), "read", 5.0);
    return;
  }
  const double host_time = hooks_.host_time();
  const double device_time = frame.getTimestamp() * 1e-6;  // [us] of the device clock
  last_frame_ = started;
  const bool depth = kind == StreamKind::kDepth;
  const std::uint64_t gap = (depth ? depth_gaps_ : colour_gaps_).add(frame.getFrameIndex());

  const FrameGeometry geometry{frame.getWidth(), frame.getHeight(), frame.getStrideInBytes(), frame.getDataSize(),
                               static_cast<int>(frame.getVideoMode().getPixelFormat())};
  const int bpp = depth ? 2 : 3;
  const std::string bad = checkFrameGeometry(
      geometry, kWidth, kHeight, bpp,
      depth ? static_cast<int>(openni::PIXEL_FORMAT_DEPTH_1_MM) : static_cast<int>(openni::PIXEL_FORMAT_RGB888));
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.index_gaps += gap;
    if (!bad.empty()) ++status_.corrupt;
  }
  if (!bad.empty()) {
    log(LogLevel::kWarn,
        std::string("dropped a corrupt ") + (depth ? "depth" : "colour") + " frame from the Kinect: " + bad, "corrupt",
        5.0);
    return;
  }

  DeviceFrame copy;
  const auto* data = static_cast<const std::uint8_t*>(frame.getData());
  copy.data.assign(data, data + static_cast<std::size_t>(kWidth) * bpp * kHeight);  // one copy, no zero-fill
  frame.release();                                                                  // back to OpenNI at once
  copy.cost_ms = msSince(started);
  copy.host_time = host_time;

  double& last_device_time = last_device_time_[depth ? 0 : 1];
  if (pair_by_device_time_ && last_device_time >= 0.0 && !(device_time > last_device_time)) {
    pair_by_device_time_ = false;
    pairer_.reset();
    log(LogLevel::kWarn, format("the Kinect's %s timestamps do not advance (%.6f s after %.6f s): pairing by host "
                                "arrival time until the streams restart",
                                depth ? "depth" : "colour", device_time, last_device_time));
  }
  last_device_time = device_time;
  auto pair = pairer_.add(kind, std::move(copy), pair_by_device_time_ ? device_time : host_time);
  if (pair) {
    DevicePair out{std::move(pair->depth),
                   std::move(pair->colour),
                   registered_,
                   colour_hfov_,
                   colour_vfov_,
                   depth_hfov_,
                   depth_vfov_};
    // The waiting frame's cost, plus this frame's read and copy and the receiver's work (publishing).
    const double waiting_ms = depth ? out.colour.cost_ms : out.depth.cost_ms;
    hooks_.on_pair(out);
    cost_.add(waiting_ms + msSince(started));
  }
  std::lock_guard<std::mutex> lock(status_mutex_);
  status_.paired = pairer_.paired();
  status_.unpaired = pairer_.dropped();
  status_.pair_offset = pairer_.offset();
}

}  // namespace driver
}  // namespace kinect_vo
