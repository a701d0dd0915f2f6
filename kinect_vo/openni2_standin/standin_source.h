#pragma once
// What the stand-in Kinect serves, without OpenNI: its settings from the environment, and the frames of a
// TUM-format directory or of a synthetic scene, as a Kinect v1 delivers them (640x480 RGB888 and depth in mm).

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/tum_dataset.h"

namespace kinect_vo {
namespace standin {

/// Settings of the stand-in, read from the environment of the process that loads OpenNI2.
struct StandinConfig {
  /// KINECT_STANDIN_DATASET: a TUM-format directory (associations.txt, rgb/, depth/, dataset.yaml with
  /// depth_scale), or "synthetic" for the built-in scene (see SyntheticScene). Unset: no device appears.
  std::string dataset;
  bool loop = true;            ///< KINECT_STANDIN_LOOP (1/0): start over at the end, else go silent
  double fps = 30.0;           ///< KINECT_STANDIN_FPS [Hz]
  double depth_delay = 0.007;  ///< KINECT_STANDIN_DEPTH_DELAY_MS [ms]: depth frame k after colour frame k
  /// KINECT_STANDIN_UNPLUG_FILE: while this file exists the device is unplugged (disconnect event, streams
  /// stop); when it goes, the device reappears (connect event). Relative paths: to the working directory.
  std::string unplug_file;
  double unplug_at = -1.0;  ///< KINECT_STANDIN_UNPLUG_AT [s] after the driver loads: one timed unplug
  double unplug_for = 1.0;  ///< KINECT_STANDIN_UNPLUG_FOR [s]: how long the timed unplug lasts
  int corrupt_every = 0;    ///< KINECT_STANDIN_CORRUPT_EVERY [frames]: every Nth frame of each stream
                            ///< comes at 320x240 (a corrupt frame); 0: never
  int cache_frames = 300;   ///< KINECT_STANDIN_CACHE [frames]: decoded frames kept in memory
  /// KINECT_STANDIN_COLOUR_LAG_MS, KINECT_STANDIN_DEPTH_LAG_MS [ms]: frame k of that stream leaves up to this much
  /// late (a fixed pseudo-random share of it per k and stream), as on a host too loaded to read a stream in time;
  /// its device timestamp stays k / fps (+ depth_delay). 0: never
  double colour_lag = 0.0, depth_lag = 0.0;

  static StandinConfig fromEnvironment();
  /// One line for logs.
  std::string describe() const;
};

/// One frame pair as the Kinect delivers it after depth-to-colour registration (or not).
struct SourceFrame {
  cv::Mat rgb;       ///< CV_8UC3, R G B order, 640x480
  cv::Mat depth_mm;  ///< CV_16UC1 [mm], 0 = no measurement, 640x480
};

/// The built-in scene, with edges at known pixels: a background wall at 2 m and a box at 1 m whose left edge
/// moves 4 px per frame (so a depth frame paired with the wrong colour frame shows), drawn white on a dark
/// textured background in colour. Registered depth has the box on exactly the colour box's pixels;
/// unregistered depth is seen from the depth camera 25 mm to the colour camera's left, so it is shifted right
/// by fx * 0.025 / z (13 px at 1 m).
struct SyntheticScene {
  static constexpr int kWidth = 640, kHeight = 480;
  static constexpr double kFx = 525.0;                   ///< [px]
  static constexpr int kBoxTop = 140, kBoxBottom = 340;  ///< rows [top, bottom)
  static constexpr int kBoxWidth = 200;                  ///< [px]
  static constexpr int kBackgroundMm = 2000, kBoxMm = 1000;
  static constexpr double kBaseline = 0.025;  ///< [m] depth camera to colour camera
  /// First column of the box in colour (and registered depth) for frame `index`.
  static int boxLeft(std::size_t index) { return 160 + 4 * static_cast<int>(index % 40); }
  static SourceFrame render(std::size_t index, bool registered);
};

/// The frames the stand-in serves: decoded once and cached (a background thread decodes ahead), so a looping
/// sequence costs nothing after its first pass. Thread-safe.
class FrameSource {
 public:
  ~FrameSource();
  /// Opens `config.dataset`. Returns an empty string on success, else why not.
  std::string open(const StandinConfig& config);
  std::size_t size() const { return size_; }
  double horizontalFov() const { return hfov_; }  ///< [rad]
  double verticalFov() const { return vfov_; }    ///< [rad]
  const std::string& name() const { return name_; }
  /// Frame `index` (< size()) with depth registered to colour or not. Only the synthetic scene has an
  /// unregistered view; a TUM directory is served as it is (with depth_registered_to_rgb: false, TumDataset
  /// registers it). Null when the files cannot be decoded (the reason goes to lastError()). Shares the cached
  /// images: never modify them.
  std::shared_ptr<const SourceFrame> get(std::size_t index, bool registered);
  std::string lastError() const;

 private:
  std::shared_ptr<const SourceFrame> decode(std::size_t index, std::string& error) const;

  StandinConfig config_;
  bool synthetic_ = false;
  kinect_vo::TumDataset dataset_;
  std::size_t size_ = 0;
  double hfov_ = 0.0, vfov_ = 0.0;
  std::string name_;
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<const SourceFrame>> cache_;  // registered frames (TUM data comes registered)
  std::string last_error_;
  std::atomic<bool> stop_{false};
  std::thread prefetch_;
};

}  // namespace standin
}  // namespace kinect_vo
