// libFuzzer target: sensor_msgs/Image and sensor_msgs/CompressedImage -> core images (the front-end's input).
// The header fields (encoding, width, height, step, endianness) and the pixel bytes come from the input, so
// steps that are no multiple of the pixel, sizes that overflow 32 bits and buffers that are too short all
// occur. Invariants: the conversions never throw; an accepted image has the promised size and type, and
// accepted depth is finite and non-negative.

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <sensor_msgs/image_encodings.h>

#include "fuzz_input.h"
#include "kinect_vo/ros/conversions.h"

namespace {

// A violated invariant is a finding: say which one, then abort so libFuzzer keeps the input.
#define check(condition)                                                                \
  do {                                                                                  \
    if (!(condition)) {                                                                 \
      std::fprintf(stderr, "invariant violated: %s (line %d)\n", #condition, __LINE__); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

const char* const kEncodings[] = {"bgr8", "rgb8", "mono8", "bgra8", "rgba8", "16UC1", "mono16", "32FC1", "yuv422", ""};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static const bool quiet = [] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    return true;
  }();
  (void)quiet;
  using kinect_vo::fuzz::FuzzInput;
  FuzzInput in(data, size);
  const uint8_t mode = in.take<uint8_t>();
  if (mode < 128) {
    sensor_msgs::Image msg;
    msg.encoding = kEncodings[in.take<uint8_t>() % (sizeof(kEncodings) / sizeof(kEncodings[0]))];
    // Mostly small sizes (the interesting layouts), sometimes raw 32-bit values (overflow, absurd sizes).
    const bool raw = (mode & 1) != 0;
    const uint32_t w = in.take<uint32_t>(), h = in.take<uint32_t>(), step = in.take<uint32_t>();
    msg.width = raw ? w : w % 64;
    msg.height = raw ? h : h % 64;
    msg.step = raw ? step : step % 512;
    msg.is_bigendian = (mode & 2) != 0;
    msg.data = in.rest();
    cv::Mat out;
    const bool depth = msg.encoding == "16UC1" || msg.encoding == "mono16" || msg.encoding == "32FC1";
    const std::string error =
        depth ? kinect_vo::convert::depthToMetres(msg, out) : kinect_vo::convert::colourToBgr(msg, out);
    if (error.empty()) {
      check(out.rows == static_cast<int>(msg.height) && out.cols == static_cast<int>(msg.width));
      if (depth) {
        check(out.type() == CV_32FC1);
        for (int r = 0; r < out.rows; ++r)
          for (int c = 0; c < out.cols; ++c) check(std::isfinite(out.at<float>(r, c)) && out.at<float>(r, c) >= 0.0f);
      } else {
        check(out.type() == CV_8UC3);
      }
    }
  } else {
    sensor_msgs::CompressedImage msg;
    msg.format = (mode & 1) ? "16UC1; compressedDepth" : "jpeg";
    msg.data = in.rest();
    cv::Mat out;
    const std::string error = (mode & 2) ? kinect_vo::convert::compressedDepthToMetres(msg, out)
                                         : kinect_vo::convert::compressedColourToBgr(msg, out);
    if (error.empty()) {
      check(out.rows > 0 && out.cols > 0 && out.rows <= 16384 && out.cols <= 16384);
      check(out.type() == ((mode & 2) ? CV_32FC1 : CV_8UC3));
    }
  }
  return 0;
}
