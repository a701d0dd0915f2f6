#pragma once
// The Kinect v1 through OpenNI2, without ROS: one device thread opens the device (retrying while there is none),
// streams depth and colour at 640x480 and 30 Hz while the user wants them, pairs them by device timestamps
// (FramePairer) and hands each pair on, copied once out of OpenNI; an unplug, a silent device or a failure closes
// the device and starts over. The driver nodelet (kinect_vo/KinectDriver) turns the pairs into messages.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <OpenNI.h>

#include "kinect_vo/driver/frame_pairing.h"

namespace kinect_vo {
namespace driver {

/// One frame copied out of OpenNI, packed (rgb8 or 16UC1 [mm], 640x480).
struct DeviceFrame {
  std::vector<std::uint8_t> data;
  double cost_ms = 0.0;    ///< time spent on it so far [ms]
  double host_time = 0.0;  ///< DeviceHooks::host_time when it was read [s]: the pair's stamp is the colour one's
};

/// A paired depth and colour frame and what the receiver needs to describe them.
struct DevicePair {
  DeviceFrame depth, colour;
  bool registered = false;                      ///< depth is in the colour camera's geometry
  double colour_hfov = 0.0, colour_vfov = 0.0;  ///< [rad]
  double depth_hfov = 0.0, depth_vfov = 0.0;    ///< [rad]
};

enum class LogLevel { kInfo, kWarn, kError };

struct DeviceHooks {
  std::function<bool()> wanted;                           ///< should the streams run (someone subscribes)
  std::function<double()> host_time;                      ///< the stamp for a frame read now [s]
  std::function<void(DevicePair&)> on_pair;               ///< in the device thread; may take the buffers
  std::function<void(LogLevel, const std::string&)> log;  ///< a line for people (already throttled)
};

class KinectDevice : private openni::OpenNI::DeviceConnectedListener,
                     private openni::OpenNI::DeviceDisconnectedListener {
 public:
  /// `settings` sanitised; the hooks are called from the device thread only.
  KinectDevice(DeviceSettings settings, DeviceHooks hooks);
  ~KinectDevice() override { stop(); }

  /// Starts the device thread; every OpenNI call happens there. Call once.
  void start();
  /// Stops the thread, closes the device and shuts OpenNI down. Idempotent.
  void stop();

  /// Wakes the device thread: the subscribers changed (it looks again at once instead of within 0.5 s).
  void wake();
  DeviceStatus status() const;
  CostStats::Snapshot cost() const { return cost_.snapshot(); }

 private:
  using SteadyClock = std::chrono::steady_clock;

  void run();
  void step();
  bool initializeOpenNI();
  bool openDevice();
  bool configureStream(openni::VideoStream& stream, openni::SensorType type, openni::PixelFormat format,
                       const char* what);
  void closeDevice();
  bool startStreams();
  void stopStreams();
  void handleFrame(StreamKind kind, openni::VideoStream& stream);
  void waitFor(double seconds);
  void setState(const std::string& state, const std::string& problem = "");
  /// Logs `text`, at most once per `every` seconds for `key` (0: always).
  void log(LogLevel level, const std::string& text, const char* key = nullptr, double every = 0.0);
  void onDeviceConnected(const openni::DeviceInfo* info) override;
  void onDeviceDisconnected(const openni::DeviceInfo* info) override;

  DeviceSettings settings_;
  DeviceHooks hooks_;

  // Device thread only.
  bool openni_ready_ = false, streaming_ = false, registered_ = false;
  openni::Device device_;
  openni::VideoStream depth_stream_, colour_stream_;
  double depth_hfov_ = 0.0, depth_vfov_ = 0.0, colour_hfov_ = 0.0, colour_vfov_ = 0.0;  // [rad]
  FramePairer<DeviceFrame> pairer_;
  FrameIndexGaps depth_gaps_, colour_gaps_;
  // Last device timestamp per stream [s] (depth, colour), and whether they advance (else pair by host time).
  double last_device_time_[2] = {-1.0, -1.0};
  bool pair_by_device_time_ = true;
  SteadyClock::time_point last_frame_;
  std::map<std::string, SteadyClock::time_point> last_logged_;

  // Shared between threads.
  std::atomic<bool> stop_{false}, device_lost_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  bool woken_ = false;
  mutable std::mutex status_mutex_;
  DeviceStatus status_;
  std::string open_uri_;  // guarded by status_mutex_: the device the listeners watch
  CostStats cost_;
  std::thread thread_;
};

}  // namespace driver
}  // namespace kinect_vo
