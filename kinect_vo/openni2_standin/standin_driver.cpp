// The stand-in Kinect: an OpenNI2 driver plugin (built against Driver/OniDriverAPI.h) that serves a TUM-format
// directory or a synthetic scene as a Kinect v1 does through the libfreenect plugin: one device, a depth stream
// (DEPTH_1_MM) and a colour stream (RGB888), each 640x480 at 30 Hz, free-running (no frame sync), with
// depth-to-colour registration as a device property. It can simulate unplugging (device disconnected event,
// streams stop, device comes back) and corrupt frames. Settings come from the environment (StandinConfig).
//
// OpenNI2 loads it from <dir of the loaded libOpenNI2.so.0>/OpenNI2/Drivers/ as libKinectStandin.so.0; the
// build puts it in a private folder of its own, selected with LD_LIBRARY_PATH, so only it is loaded.

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

// OniDriverAPI.h's export macro allocates the driver with these (XnLib's, which Debian does not ship).
#define XN_NEW(type, arg) new type(arg)
#define XN_DELETE(p) delete (p)
#include <Driver/OniDriverAPI.h>

#include "standin_source.h"

namespace kinect_vo {
namespace standin {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kWidth = SyntheticScene::kWidth, kHeight = SyntheticScene::kHeight;
constexpr char kUri[] = "standin://kinect";

void say(const std::string& text) { std::fprintf(stderr, "[kinect stand-in] %s\n", text.c_str()); }

bool fileExists(const std::string& path) {
  struct stat st;
  return !path.empty() && ::stat(path.c_str(), &st) == 0;
}

int bytesPerPixel(OniPixelFormat format) { return format == ONI_PIXEL_FORMAT_RGB888 ? 3 : 2; }

/// Shared by a device and its streams.
struct DeviceState {
  std::atomic<bool> alive{true};  // false once unplugged: the streams go silent
  std::atomic<int> registration{ONI_IMAGE_REGISTRATION_OFF};
  Clock::time_point start = Clock::now();  // the device clock: frame k is due at start + k / fps
};

class StandinStream : public oni::driver::StreamBase {
 public:
  StandinStream(OniSensorType type, const StandinConfig& config, std::shared_ptr<FrameSource> source,
                std::shared_ptr<DeviceState> device)
      : type_(type), config_(config), source_(std::move(source)), device_(std::move(device)) {
    mode_.pixelFormat = type == ONI_SENSOR_DEPTH ? ONI_PIXEL_FORMAT_DEPTH_1_MM : ONI_PIXEL_FORMAT_RGB888;
    mode_.resolutionX = kWidth;
    mode_.resolutionY = kHeight;
    mode_.fps = static_cast<int>(std::lround(config.fps));
  }
  ~StandinStream() override { stop(); }

  OniStatus start() override {
    std::lock_guard<std::mutex> lock(run_mutex_);
    if (running_) return ONI_STATUS_OK;
    running_ = true;
    thread_ = std::thread(&StandinStream::run, this);
    return ONI_STATUS_OK;
  }

  void stop() override {
    {
      std::lock_guard<std::mutex> lock(run_mutex_);
      if (!running_) return;
      running_ = false;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  int getRequiredFrameSize() override { return kWidth * kHeight * bytesPerPixel(mode_.pixelFormat); }

  OniBool isPropertySupported(int id) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
      case ONI_STREAM_PROPERTY_VERTICAL_FOV:
      case ONI_STREAM_PROPERTY_STRIDE:
      case ONI_STREAM_PROPERTY_MIRRORING:
      case ONI_STREAM_PROPERTY_CROPPING:
        return TRUE;
      case ONI_STREAM_PROPERTY_MAX_VALUE:
      case ONI_STREAM_PROPERTY_MIN_VALUE:
        return type_ == ONI_SENSOR_DEPTH;
      case ONI_STREAM_PROPERTY_AUTO_WHITE_BALANCE:
      case ONI_STREAM_PROPERTY_AUTO_EXPOSURE:
        return type_ == ONI_SENSOR_COLOR;
      default:
        return FALSE;
    }
  }

  OniStatus getProperty(int id, void* data, int* size) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
        return put(mode_, data, size);
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
        return put(static_cast<float>(source_->horizontalFov()), data, size);
      case ONI_STREAM_PROPERTY_VERTICAL_FOV:
        return put(static_cast<float>(source_->verticalFov()), data, size);
      case ONI_STREAM_PROPERTY_STRIDE:
        return put(kWidth * bytesPerPixel(mode_.pixelFormat), data, size);
      case ONI_STREAM_PROPERTY_MIRRORING:
        return put(static_cast<OniBool>(mirroring_.load()), data, size);
      case ONI_STREAM_PROPERTY_CROPPING: {
        OniCropping none{};
        return put(none, data, size);
      }
      case ONI_STREAM_PROPERTY_MAX_VALUE:
        if (type_ != ONI_SENSOR_DEPTH) break;
        return put(10000, data, size);  // [mm], as the Kinect's 1 mm mode reports
      case ONI_STREAM_PROPERTY_MIN_VALUE:
        if (type_ != ONI_SENSOR_DEPTH) break;
        return put(0, data, size);
      case ONI_STREAM_PROPERTY_AUTO_WHITE_BALANCE:
      case ONI_STREAM_PROPERTY_AUTO_EXPOSURE:
        if (type_ != ONI_SENSOR_COLOR) break;
        return put(static_cast<OniBool>(TRUE), data, size);
      default:
        break;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }

  OniStatus setProperty(int id, const void* data, int size) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE: {
        if (size != static_cast<int>(sizeof(OniVideoMode))) return ONI_STATUS_BAD_PARAMETER;
        const OniVideoMode& wanted = *static_cast<const OniVideoMode*>(data);
        // Only the mode this stand-in (and the application) needs: 640x480 at the configured rate.
        if (wanted.pixelFormat != mode_.pixelFormat || wanted.resolutionX != kWidth || wanted.resolutionY != kHeight ||
            wanted.fps != mode_.fps)
          return ONI_STATUS_NOT_SUPPORTED;
        return ONI_STATUS_OK;
      }
      case ONI_STREAM_PROPERTY_MIRRORING:
        if (size != static_cast<int>(sizeof(OniBool))) return ONI_STATUS_BAD_PARAMETER;
        mirroring_ = *static_cast<const OniBool*>(data) != FALSE;
        return ONI_STATUS_OK;
      case ONI_STREAM_PROPERTY_AUTO_WHITE_BALANCE:
      case ONI_STREAM_PROPERTY_AUTO_EXPOSURE:
        return type_ == ONI_SENSOR_COLOR ? ONI_STATUS_OK : ONI_STATUS_NOT_SUPPORTED;
      default:
        return ONI_STATUS_NOT_SUPPORTED;
    }
  }

 private:
  template <typename T>
  static OniStatus put(const T& value, void* data, int* size) {
    if (*size < static_cast<int>(sizeof(T))) return ONI_STATUS_BAD_PARAMETER;
    std::memcpy(data, &value, sizeof(T));
    *size = sizeof(T);
    return ONI_STATUS_OK;
  }

  // Serves frame k of the sequence at device time k / fps (depth depth_delay later), like a free-running sensor.
  void run() {
    const double period = 1.0 / config_.fps;
    const double delay = type_ == ONI_SENSOR_DEPTH ? config_.depth_delay : 0.0;
    auto due = [&](long k) {
      return device_->start +
             std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(k * period + delay));
    };
    const double since_start = std::chrono::duration<double>(Clock::now() - device_->start).count();
    long k = static_cast<long>(std::ceil((since_start - delay) / period));
    if (k < 0) k = 0;
    std::unique_lock<std::mutex> lock(run_mutex_);
    while (running_) {
      if (wake_.wait_until(lock, due(k), [this] { return !running_; })) break;
      // Fell more than a frame behind (the process was starved): skip to now, as a sensor would.
      const long now_k = static_cast<long>(
          std::floor((std::chrono::duration<double>(Clock::now() - device_->start).count() - delay) / period));
      if (now_k > k) k = now_k;
      const long frame_k = k++;
      if (!device_->alive) continue;  // unplugged: nothing comes any more
      if (!config_.loop && static_cast<std::size_t>(frame_k) >= source_->size()) continue;
      const double lag = type_ == ONI_SENSOR_DEPTH ? config_.depth_lag : config_.colour_lag;
      if (lag > 0.0) {
        // A fixed share of the lag per frame and stream (Knuth's multiplicative hash), so runs see the same late
        // frames.
        const std::uint32_t key = static_cast<std::uint32_t>(frame_k) ^ (type_ == ONI_SENSOR_DEPTH ? 0x5bd1e995u : 0u);
        const double share = static_cast<double>((key * 2654435761u) >> 8) / (1u << 24);
        if (wake_.wait_for(lock, std::chrono::duration<double>(share * lag), [this] { return !running_; })) break;
      }
      lock.unlock();
      serve(static_cast<std::size_t>(frame_k) % source_->size(), frame_k * period + delay);
      lock.lock();
    }
  }

  void serve(std::size_t index, double device_time) {
    const bool registered = device_->registration == ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR;
    std::shared_ptr<const SourceFrame> source = source_->get(index, registered);
    if (!source) {
      if (!decode_error_reported_) say("cannot serve frame " + std::to_string(index) + ": " + source_->lastError());
      decode_error_reported_ = true;
      return;
    }
    OniFrame* frame = getServices().acquireFrame();
    if (!frame) return;
    ++served_;
    const bool corrupt = config_.corrupt_every > 0 && served_ % config_.corrupt_every == 0;
    const int width = corrupt ? kWidth / 2 : kWidth, height = corrupt ? kHeight / 2 : kHeight;
    const int bpp = bytesPerPixel(mode_.pixelFormat);
    const cv::Mat& image = type_ == ONI_SENSOR_DEPTH ? source->depth_mm : source->rgb;
    cv::Mat out(height, width, image.type(), frame->data, static_cast<size_t>(width) * bpp);
    const cv::Mat in = corrupt ? image(cv::Rect(0, 0, width, height)) : image;
    if (mirroring_)
      cv::flip(in, out, 1);
    else
      in.copyTo(out);
    frame->dataSize = width * height * bpp;
    frame->sensorType = type_;
    frame->timestamp = static_cast<uint64_t>(device_time * 1e6);  // [us] of the device clock
    frame->frameIndex = static_cast<int>(served_);
    frame->width = width;
    frame->height = height;
    frame->videoMode = mode_;
    frame->videoMode.resolutionX = width;
    frame->videoMode.resolutionY = height;
    frame->croppingEnabled = FALSE;
    frame->cropOriginX = 0;
    frame->cropOriginY = 0;
    frame->stride = width * bpp;
    raiseNewFrame(frame);
    getServices().releaseFrame(frame);
  }

  const OniSensorType type_;
  const StandinConfig config_;
  std::shared_ptr<FrameSource> source_;
  std::shared_ptr<DeviceState> device_;
  OniVideoMode mode_{};
  std::atomic<bool> mirroring_{false};
  long served_ = 0;
  bool decode_error_reported_ = false;
  std::mutex run_mutex_;
  std::condition_variable wake_;
  bool running_ = false;
  std::thread thread_;
};

class StandinDevice : public oni::driver::DeviceBase {
 public:
  StandinDevice(const StandinConfig& config, std::shared_ptr<FrameSource> source)
      : config_(config), source_(std::move(source)), state_(std::make_shared<DeviceState>()) {
    const int fps = static_cast<int>(std::lround(config.fps));
    depth_mode_ = {ONI_PIXEL_FORMAT_DEPTH_1_MM, kWidth, kHeight, fps};
    colour_mode_ = {ONI_PIXEL_FORMAT_RGB888, kWidth, kHeight, fps};
    sensors_[0] = {ONI_SENSOR_DEPTH, 1, &depth_mode_};
    sensors_[1] = {ONI_SENSOR_COLOR, 1, &colour_mode_};
  }

  void unplug() { state_->alive = false; }

  OniStatus getSensorInfoList(OniSensorInfo** infos, int* count) override {
    *infos = sensors_;
    *count = 2;
    return ONI_STATUS_OK;
  }

  oni::driver::StreamBase* createStream(OniSensorType type) override {
    if (type != ONI_SENSOR_DEPTH && type != ONI_SENSOR_COLOR) return nullptr;
    return new StandinStream(type, config_, source_, state_);
  }

  void destroyStream(oni::driver::StreamBase* stream) override { delete stream; }

  OniBool isImageRegistrationModeSupported(OniImageRegistrationMode mode) override {
    return mode == ONI_IMAGE_REGISTRATION_OFF || mode == ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR;
  }

  OniBool isPropertySupported(int id) override {
    return id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION || id == ONI_DEVICE_PROPERTY_SERIAL_NUMBER ||
           id == ONI_DEVICE_PROPERTY_DRIVER_VERSION;
  }

  OniStatus getProperty(int id, void* data, int* size) override {
    if (id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION) {
      if (*size < static_cast<int>(sizeof(OniImageRegistrationMode))) return ONI_STATUS_BAD_PARAMETER;
      const OniImageRegistrationMode mode = static_cast<OniImageRegistrationMode>(state_->registration.load());
      std::memcpy(data, &mode, sizeof(mode));
      *size = sizeof(mode);
      return ONI_STATUS_OK;
    }
    if (id == ONI_DEVICE_PROPERTY_SERIAL_NUMBER) {
      const std::string serial = "standin-" + source_->name();
      if (*size <= 0) return ONI_STATUS_BAD_PARAMETER;
      const int n = std::min<int>(*size - 1, static_cast<int>(serial.size()));
      std::memcpy(data, serial.data(), n);
      static_cast<char*>(data)[n] = '\0';
      *size = n + 1;
      return ONI_STATUS_OK;
    }
    if (id == ONI_DEVICE_PROPERTY_DRIVER_VERSION) {
      if (*size < static_cast<int>(sizeof(OniVersion))) return ONI_STATUS_BAD_PARAMETER;
      const OniVersion version{0, 1, 0, 0};
      std::memcpy(data, &version, sizeof(version));
      *size = sizeof(version);
      return ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }

  OniStatus setProperty(int id, const void* data, int size) override {
    if (id != ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION) return ONI_STATUS_NOT_SUPPORTED;
    if (size != static_cast<int>(sizeof(OniImageRegistrationMode))) return ONI_STATUS_BAD_PARAMETER;
    const OniImageRegistrationMode mode = *static_cast<const OniImageRegistrationMode*>(data);
    if (!isImageRegistrationModeSupported(mode)) return ONI_STATUS_NOT_SUPPORTED;
    state_->registration = mode;
    return ONI_STATUS_OK;
  }

 private:
  const StandinConfig config_;
  std::shared_ptr<FrameSource> source_;
  std::shared_ptr<DeviceState> state_;
  OniVideoMode depth_mode_{}, colour_mode_{};
  OniSensorInfo sensors_[2];
};

class StandinDriver : public oni::driver::DriverBase {
 public:
  explicit StandinDriver(OniDriverServices* services) : DriverBase(services) {
    std::memset(&info_, 0, sizeof(info_));
    std::snprintf(info_.uri, sizeof(info_.uri), "%s", kUri);
    std::snprintf(info_.vendor, sizeof(info_.vendor), "Microsoft");
    std::snprintf(info_.name, sizeof(info_.name), "Kinect (stand-in)");
    info_.usbVendorId = 0x045e;  // the Kinect v1 camera's USB ids
    info_.usbProductId = 0x02ae;
  }
  ~StandinDriver() override { shutdown(); }

  OniStatus initialize(oni::driver::DeviceConnectedCallback connected,
                       oni::driver::DeviceDisconnectedCallback disconnected,
                       oni::driver::DeviceStateChangedCallback state_changed, void* cookie) override {
    const OniStatus status = DriverBase::initialize(connected, disconnected, state_changed, cookie);
    if (status != ONI_STATUS_OK) return status;
    config_ = StandinConfig::fromEnvironment();
    source_ = std::make_shared<FrameSource>();
    const std::string error = source_->open(config_);
    if (!error.empty()) {
      // Loaded but with nothing to serve: like the real plugin with no Kinect plugged in.
      say("no device: " + error);
      return ONI_STATUS_OK;
    }
    say("serving " + std::to_string(source_->size()) + " frames as " + kUri + ": " + config_.describe());
    loaded_ = Clock::now();
    if (present()) {
      connected_ = true;
      deviceConnected(&info_);
    } else {
      say("starts unplugged");
    }
    watching_ = true;
    watcher_ = std::thread(&StandinDriver::watch, this);
    return ONI_STATUS_OK;
  }

  oni::driver::DeviceBase* deviceOpen(const char* uri, const char* /*mode*/) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!connected_ || !uri || std::strcmp(uri, kUri) != 0) return nullptr;
    auto* device = new StandinDevice(config_, source_);
    open_.insert(device);
    return device;
  }

  void deviceClose(oni::driver::DeviceBase* device) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_.erase(static_cast<StandinDevice*>(device));
    }
    delete device;
  }

  // Called by OpenNI with its own lock held: must not take ours (the watcher calls OpenNI with ours free).
  OniStatus tryDevice(const char* /*uri*/) override { return ONI_STATUS_ERROR; }

  void shutdown() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      watching_ = false;
    }
    wake_.notify_all();
    if (watcher_.joinable()) watcher_.join();
  }

 private:
  bool present() const {
    if (fileExists(config_.unplug_file)) return false;
    if (config_.unplug_at >= 0.0) {
      const double t = std::chrono::duration<double>(Clock::now() - loaded_).count();
      if (t >= config_.unplug_at && t < config_.unplug_at + config_.unplug_for) return false;
    }
    return true;
  }

  // Polls the unplug controls every 50 ms and raises the hot-plug events OpenNI expects from a USB driver.
  void watch() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (watching_) {
      wake_.wait_for(lock, std::chrono::milliseconds(50), [this] { return !watching_; });
      if (!watching_) break;
      const bool now_present = present();
      if (now_present == connected_) continue;
      connected_ = now_present;
      if (!now_present)
        for (StandinDevice* device : open_) device->unplug();
      lock.unlock();  // OpenNI's callbacks take OpenNI's lock
      if (now_present) {
        say("plugged in");
        deviceConnected(&info_);
      } else {
        say("unplugged");
        deviceDisconnected(&info_);
      }
      lock.lock();
    }
  }

  OniDeviceInfo info_;
  StandinConfig config_;
  std::shared_ptr<FrameSource> source_;
  Clock::time_point loaded_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool watching_ = false;
  bool connected_ = false;
  std::set<StandinDevice*> open_;
  std::thread watcher_;
};

}  // namespace

}  // namespace standin
}  // namespace kinect_vo

ONI_EXPORT_DRIVER(kinect_vo::standin::StandinDriver)
