#include "kinect_vo/rgbd_frame.h"

#include <cmath>

namespace kinect_vo {

std::string convertDepthToMetres(const cv::Mat& raw, const DepthEncoding& encoding, cv::Mat& depth_m) {
  if (raw.empty()) {
    depth_m.release();
    return "depth image is empty";
  }
  if (raw.channels() != 1) {
    depth_m.release();
    return "depth image has " + std::to_string(raw.channels()) + " channels, expected 1";
  }
  if (raw.depth() == CV_16U) {
    if (!(encoding.depth_scale > 0.0) || !std::isfinite(encoding.depth_scale)) {
      depth_m.release();
      return "depth_scale must be positive";
    }
    depth_m.create(raw.size(), CV_32FC1);
    const float scale = static_cast<float>(1.0 / encoding.depth_scale);
    // A lookup table makes the invalid-value test free whatever the list's length.
    const bool plain_zero = encoding.invalid_values.size() == 1 && encoding.invalid_values[0] == 0;
    for (int r = 0; r < raw.rows; ++r) {
      const uint16_t* in = raw.ptr<uint16_t>(r);
      float* out = depth_m.ptr<float>(r);
      for (int c = 0; c < raw.cols; ++c) out[c] = in[c] * scale;
      if (!plain_zero) {
        for (int c = 0; c < raw.cols; ++c)
          for (int bad : encoding.invalid_values)
            if (in[c] == bad) out[c] = 0.0f;
      }
    }
    return {};
  }
  if (raw.depth() == CV_32F) {
    depth_m.create(raw.size(), CV_32FC1);
    for (int r = 0; r < raw.rows; ++r) {
      const float* in = raw.ptr<float>(r);
      float* out = depth_m.ptr<float>(r);
      for (int c = 0; c < raw.cols; ++c) out[c] = (std::isfinite(in[c]) && in[c] > 0.0f) ? in[c] : 0.0f;
    }
    return {};
  }
  depth_m.release();
  if (raw.depth() == CV_8U) return "8-bit depth is not supported (expected 16-bit millimetres or 32-bit metres)";
  return "unsupported depth element type (expected 16UC1 or 32FC1)";
}

std::string validateFrame(const RgbdFrame& frame) {
  if (frame.bgr.empty()) return "colour image is empty";
  if (frame.depth.empty()) return "depth image is empty";
  if (frame.bgr.type() != CV_8UC3) return "colour image must be 8-bit, 3 channels";
  if (frame.depth.type() != CV_32FC1) return "depth must be converted to CV_32FC1 metres first";
  if (frame.bgr.size() != frame.depth.size())
    return "colour " + std::to_string(frame.bgr.cols) + "x" + std::to_string(frame.bgr.rows) + " and depth " +
           std::to_string(frame.depth.cols) + "x" + std::to_string(frame.depth.rows) + " differ in size";
  const std::string camera_error = frame.camera.validate();
  if (!camera_error.empty()) return camera_error;
  if (frame.camera.width != frame.bgr.cols || frame.camera.height != frame.bgr.rows)
    return "image " + std::to_string(frame.bgr.cols) + "x" + std::to_string(frame.bgr.rows) +
           " does not match the camera model " + std::to_string(frame.camera.width) + "x" +
           std::to_string(frame.camera.height);
  if (!std::isfinite(frame.stamp)) return "stamp is not finite";
  return {};
}

}  // namespace kinect_vo
