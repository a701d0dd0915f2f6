#pragma once
// ROS-free pieces of the Kinect driver: pairing depth and colour frames by time (the driver gives the device
// timestamps: the Kinect's OpenNI2 plugin has no frame sync but one device clock), checking a frame's geometry,
// default intrinsics from a stream's field of view, per-frame cost statistics, the settings and the status.

#include <cmath>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace kinect_vo {
namespace driver {

enum class StreamKind { kDepth, kColour };

/// Pairs frames of two free-running streams (depth, colour) by their times [s] (device timestamps, or host
/// arrival times; the tests below feed both).
///
/// The two streams run at one rate with a phase between them that the device does not tell (and host arrival
/// adds jitter). The pairer learns that phase, `offset()` = depth time - colour time of the pairs it made, and
/// pairs a depth frame with a colour frame when their time difference is within `max_offset` of it. Centred on
/// the phase, half a frame period either way is the widest window that can never take a neighbouring frame,
/// so a late frame still finds its own partner, not the next one.
/// Each stream keeps at most one waiting frame, the newest. A frame is dropped (and counted) when a newer frame
/// of its own stream replaces it, or when the other stream has moved on so far that it can no longer pair.
/// With both streams at the same rate and arrival jitter under `max_offset`, every frame pairs and none is
/// dropped.
/// `Frame` is any movable, default-constructible type (the driver uses its image messages; tests use ints).
/// Not thread-safe: one reader thread feeds it.
template <typename Frame>
class FramePairer {
 public:
  struct Pair {
    Frame depth;
    Frame colour;
    double depth_time = 0.0;   ///< host arrival time of the depth frame [s]
    double colour_time = 0.0;  ///< host arrival time of the colour frame [s]
  };

  /// `max_offset` [s]: how far a pair's time difference may be from the learned phase (1/60 s: half a frame
  /// period at 30 Hz). `learning_rate` [-]: weight of each new pair in the phase estimate.
  explicit FramePairer(double max_offset = 1.0 / 60.0, double learning_rate = 0.1)
      : max_offset_(max_offset), learning_rate_(learning_rate) {}

  /// Adds a frame that arrived at `host_time` [s]; takes ownership of `frame`.
  /// Returns the completed pair when this frame completes one, else nothing (the frame waits).
  std::optional<Pair> add(StreamKind kind, Frame frame, double host_time) {
    const bool depth = kind == StreamKind::kDepth;
    Slot& own = depth ? depth_ : colour_;
    Slot& other = depth ? colour_ : depth_;
    if (other.full) {
      // How far this candidate pair is from the learned phase; later frames of this stream only add to it
      // (depth) or take from it (colour).
      const double miss = (depth ? host_time - other.time : other.time - host_time) - offset_;
      if (std::fabs(miss) <= max_offset_) {
        Pair pair;
        if (depth) {
          pair.depth = std::move(frame);
          pair.depth_time = host_time;
          pair.colour = std::move(other.frame);
          pair.colour_time = other.time;
        } else {
          pair.colour = std::move(frame);
          pair.colour_time = host_time;
          pair.depth = std::move(other.frame);
          pair.depth_time = other.time;
        }
        other.clear();
        if (own.full) {  // an older frame of this stream is superseded by the pair
          own.clear();
          ++dropped_;
        }
        offset_ += learning_rate_ * (pair.depth_time - pair.colour_time - offset_);
        ++paired_;
        return pair;
      }
      if (depth ? miss > max_offset_ : miss < -max_offset_) {
        other.clear();  // too old for this frame and for any later one of this stream
        ++dropped_;
      }
    }
    if (own.full) ++dropped_;
    own.frame = std::move(frame);
    own.time = host_time;
    own.full = true;
    return std::nullopt;
  }

  /// Forgets the waiting frames without counting them as dropped (streams stopped or device lost); the
  /// learned phase goes too (a new device session has its own).
  void reset() {
    depth_.clear();
    colour_.clear();
    offset_ = 0.0;
  }

  double maxOffset() const { return max_offset_; }
  double offset() const { return offset_; }           ///< learned depth - colour arrival time [s]
  std::uint64_t paired() const { return paired_; }    ///< pairs completed
  std::uint64_t dropped() const { return dropped_; }  ///< frames that never found a partner
  bool waiting(StreamKind kind) const { return kind == StreamKind::kDepth ? depth_.full : colour_.full; }

 private:
  struct Slot {
    Frame frame{};
    double time = 0.0;
    bool full = false;
    void clear() {
      frame = Frame{};
      full = false;
    }
  };

  double max_offset_, learning_rate_;
  double offset_ = 0.0;
  Slot depth_, colour_;
  std::uint64_t paired_ = 0, dropped_ = 0;
};

/// What one frame from the device says about its layout.
struct FrameGeometry {
  int width = 0, height = 0;  ///< [px]
  int stride = 0;             ///< [bytes per row]
  int data_size = 0;          ///< [bytes]
  int pixel_format = 0;       ///< the device's pixel format code
};

/// Empty when `frame` has exactly the expected size [px], `bytes_per_pixel` rows without padding, enough data
/// and `expected_format`; otherwise why not, for a log line (a corrupt or truncated frame from the device).
std::string checkFrameGeometry(const FrameGeometry& frame, int expected_width, int expected_height, int bytes_per_pixel,
                               int expected_format);

/// Pinhole intrinsics [px].
struct Intrinsics {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
};

/// Intrinsics of an undistorted pinhole camera of `width` x `height` [px] with horizontal and vertical fields of
/// view `hfov`, `vfov` [rad]: f = (size / 2) / tan(fov / 2), principal point at the image centre
/// ((size - 1) / 2, pixel centres at integers). A field of view outside (0, pi) gives all zeros.
Intrinsics intrinsicsFromFov(int width, int height, double hfov, double vfov);

/// Per-frame cost statistics [ms]. Thread-safe: the reader thread adds, diagnostics read.
class CostStats {
 public:
  struct Snapshot {
    std::uint64_t count = 0;
    double mean_ms = 0.0, max_ms = 0.0, last_ms = 0.0;  ///< [ms]
  };
  void add(double ms);
  Snapshot snapshot() const;
  void reset();

 private:
  mutable std::mutex mutex_;
  Snapshot s_;
  double sum_ms_ = 0.0;
};

/// Counts frames a device skipped from the gaps in its frame index (OpenNI's frameIndex increases by one per
/// frame the device serves). A restart (index not increasing) is not a gap.
class FrameIndexGaps {
 public:
  /// Returns the frames skipped before `index` (0 for the first frame or after reset()).
  std::uint64_t add(int index);
  void reset() { have_last_ = false; }
  std::uint64_t total() const { return total_; }

 private:
  bool have_last_ = false;
  int last_ = 0;
  std::uint64_t total_ = 0;
};

constexpr int kWidth = 640, kHeight = 480, kFps = 30;  // [px], [px], [Hz]

/// What the user sets (the nodelet's parameters); sanitise() before use.
struct DeviceSettings {
  std::string uri;                     ///< OpenNI2 device URI; empty: the first device found
  bool registration = true;            ///< ask the device to register depth to colour
  double pair_tolerance = 1.0 / 60.0;  ///< [s] in (0, 1/kFps)
  double retry_period = 1.0;           ///< [s] >= 0.1
  double frame_timeout = 2.0;          ///< [s] > 3 frame periods

  /// Replaces each value out of its range by its default; returns one message per replacement.
  std::vector<std::string> sanitise();
};

/// OpenNI's extended error text as one line (it comes with tabs and newlines); "no details" when empty.
std::string oneLine(const std::string& text);

/// What the device thread reports (for diagnostics).
struct DeviceStatus {
  std::string state = "starting";
  std::string uri, name;
  std::string problem;  ///< why there is no device, or the last device error
  bool registered = false;
  std::uint64_t paired = 0, unpaired = 0, index_gaps = 0, corrupt = 0, reconnects = 0;
  double pair_offset = 0.0;  ///< learned depth - colour time (device timestamps) [s]
};

/// The diagnostics summary of `status`: level 0 OK, 1 WARN, 2 ERROR, and its message. Streaming without the
/// registration `registration_wanted` asked for is a warning.
std::pair<int, std::string> summarise(const DeviceStatus& status, bool registration_wanted);

}  // namespace driver
}  // namespace kinect_vo
