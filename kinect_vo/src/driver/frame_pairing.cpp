#include "kinect_vo/driver/frame_pairing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace kinect_vo {
namespace driver {

std::string checkFrameGeometry(const FrameGeometry& frame, int expected_width, int expected_height, int bytes_per_pixel,
                               int expected_format) {
  std::ostringstream why;
  if (frame.width != expected_width || frame.height != expected_height) {
    why << "size " << frame.width << "x" << frame.height << " instead of " << expected_width << "x" << expected_height;
  } else if (frame.pixel_format != expected_format) {
    why << "pixel format " << frame.pixel_format << " instead of " << expected_format;
  } else if (frame.stride != expected_width * bytes_per_pixel) {
    why << "stride " << frame.stride << " bytes instead of " << expected_width * bytes_per_pixel;
  } else if (frame.data_size < expected_width * expected_height * bytes_per_pixel) {
    why << "truncated: " << frame.data_size << " bytes instead of "
        << expected_width * expected_height * bytes_per_pixel;
  }
  return why.str();
}

Intrinsics intrinsicsFromFov(int width, int height, double hfov, double vfov) {
  Intrinsics k;
  if (width <= 0 || height <= 0 || !(hfov > 0.0 && hfov < M_PI) || !(vfov > 0.0 && vfov < M_PI)) return k;
  k.fx = 0.5 * width / std::tan(0.5 * hfov);
  k.fy = 0.5 * height / std::tan(0.5 * vfov);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

void CostStats::add(double ms) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++s_.count;
  sum_ms_ += ms;
  s_.mean_ms = sum_ms_ / static_cast<double>(s_.count);
  s_.max_ms = std::max(s_.max_ms, ms);
  s_.last_ms = ms;
}

CostStats::Snapshot CostStats::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return s_;
}

void CostStats::reset() {
  std::lock_guard<std::mutex> lock(mutex_);
  s_ = Snapshot();
  sum_ms_ = 0.0;
}

std::uint64_t FrameIndexGaps::add(int index) {
  std::uint64_t gap = 0;
  if (have_last_ && index > last_ + 1) gap = static_cast<std::uint64_t>(index - last_ - 1);
  have_last_ = true;
  last_ = index;
  total_ += gap;
  return gap;
}

std::vector<std::string> DeviceSettings::sanitise() {
  std::vector<std::string> fixed;
  char line[160];
  if (!(pair_tolerance > 0.0 && pair_tolerance < 1.0 / kFps)) {
    std::snprintf(line, sizeof(line),
                  "pair_tolerance %.4f s must be in (0, %.4f) s (under a frame period): using 1/60 s", pair_tolerance,
                  1.0 / kFps);
    fixed.emplace_back(line);
    pair_tolerance = 1.0 / 60.0;
  }
  if (!(retry_period >= 0.1)) {
    std::snprintf(line, sizeof(line), "retry_period %.3f s is below 0.1 s: using 1 s", retry_period);
    fixed.emplace_back(line);
    retry_period = 1.0;
  }
  if (!(frame_timeout > 3.0 / kFps)) {
    std::snprintf(line, sizeof(line), "frame_timeout %.3f s is under three frame periods: using 2 s", frame_timeout);
    fixed.emplace_back(line);
    frame_timeout = 2.0;
  }
  return fixed;
}

std::string oneLine(const std::string& text) {
  std::string line;
  for (char c : text) {
    if (c == '\n' || c == '\t' || c == '\r') c = ' ';
    if (c == ' ' && (line.empty() || line.back() == ' ')) continue;
    line += c;
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  return line.empty() ? "no details" : line;
}

std::pair<int, std::string> summarise(const DeviceStatus& status, bool registration_wanted) {
  if (status.state == "streaming") {
    if (status.registered || !registration_wanted) return {0, "streaming"};
    return {1, "streaming, depth NOT registered to colour"};
  }
  if (status.state.rfind("connected", 0) == 0) return {0, status.state};
  return {2, status.state + (status.problem.empty() ? "" : ": ") + status.problem};
}

}  // namespace driver
}  // namespace kinect_vo
