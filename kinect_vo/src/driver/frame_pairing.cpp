#include "kinect_vo/driver/frame_pairing.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kinect_vo {
namespace driver {

std::string checkFrameGeometry(const FrameGeometry& frame, int expected_width, int expected_height,
                               int bytes_per_pixel, int expected_format) {
  std::ostringstream why;
  if (frame.width != expected_width || frame.height != expected_height) {
    why << "size " << frame.width << "x" << frame.height << " instead of " << expected_width << "x"
        << expected_height;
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

}  // namespace driver
}  // namespace kinect_vo
