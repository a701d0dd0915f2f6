#include "kinect_vo/ros/conversions.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

namespace kinect_vo {
namespace convert {

std::string normaliseFrameId(const std::string& frame_id) {
  const std::size_t first = frame_id.find_first_not_of('/');
  return first == std::string::npos ? std::string() : frame_id.substr(first);
}

namespace enc = sensor_msgs::image_encodings;
namespace {

// The largest image side accepted from a message [px]: far beyond any RGB-D camera, small enough that
// every size below fits an int (OpenCV's) with room to spare.
constexpr uint64_t kMaxImageSide = 16384;
// The farthest feature point accepted [m]: a Kinect measures up to ~10 m; anything beyond 1 km is garbage.
constexpr float kMaxPointDepth = 1000.0f;
// How far from unit length a quaternion from outside may be before it is refused rather than normalised
// (float rounding in publishers leaves ~1e-7; anything near 1 % is a bug or an attack).
constexpr double kQuaternionNormTolerance = 0.01;
// The farthest translation accepted from a pose or transform [m]: no indoor robot is 1000 km from its origin.
constexpr double kMaxTranslation = 1e6;

// Checks that the message's buffer holds what its header promises, so wrapping it cannot read out of bounds.
// All arithmetic in 64 bits: width, height and step are 32-bit fields from the wire.
std::string checkLayout(const sensor_msgs::Image& msg, int bytes_per_pixel, int bytes_per_channel) {
  if (msg.width == 0 || msg.height == 0)
    return "image is empty (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
  if (msg.width > kMaxImageSide || msg.height > kMaxImageSide)
    return "image size " + std::to_string(msg.width) + "x" + std::to_string(msg.height) + " exceeds " +
           std::to_string(kMaxImageSide) + " px per side";
  const uint64_t row = static_cast<uint64_t>(msg.width) * static_cast<uint64_t>(bytes_per_pixel);
  if (msg.step < row)
    return "step " + std::to_string(msg.step) + " is shorter than a row of " + std::to_string(row) + " bytes";
  // OpenCV needs a step in whole channel elements (it throws otherwise); padded rows of 8-bit colour are fine.
  if (msg.step % bytes_per_channel != 0)
    return "step " + std::to_string(msg.step) + " is not a multiple of the " + std::to_string(bytes_per_channel) +
           "-byte pixel";
  if (msg.step > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    return "step " + std::to_string(msg.step) + " is absurd";
  const uint64_t needed = static_cast<uint64_t>(msg.step) * (static_cast<uint64_t>(msg.height) - 1) + row;
  if (static_cast<uint64_t>(msg.data.size()) < needed)
    return "data holds " + std::to_string(msg.data.size()) + " bytes, " + msg.encoding + " " +
           std::to_string(msg.width) + "x" + std::to_string(msg.height) + " needs " + std::to_string(needed);
  return {};
}

// A decoded image no larger than a message may be (a PNG header may promise gigapixels).
std::string checkDecodedSize(const cv::Mat& image) {
  if (static_cast<uint64_t>(image.cols) > kMaxImageSide || static_cast<uint64_t>(image.rows) > kMaxImageSide)
    return "decoded image size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + " exceeds " +
           std::to_string(kMaxImageSide) + " px per side";
  return {};
}

cv::Mat wrap(const sensor_msgs::Image& msg, int type) {
  // The core only reads its inputs, so wrapping the const buffer is safe.
  return cv::Mat(static_cast<int>(msg.height), static_cast<int>(msg.width), type, const_cast<uint8_t*>(msg.data.data()),
                 msg.step);
}

bool isPng(const uint8_t* p, std::size_t n) {
  static const uint8_t kMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return n >= 8 && std::memcmp(p, kMagic, 8) == 0;
}

uint32_t bigEndian(const uint8_t* p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

// The size a PNG or JPEG promises in its header, read before decoding so that a small message cannot make
// the decoder allocate gigabytes. Returns the reason when the header is neither or is cut short.
std::string compressedImageSize(const uint8_t* p, std::size_t n, uint64_t& width, uint64_t& height) {
  if (isPng(p, n)) {
    // Signature, then the IHDR chunk: length (4), "IHDR" (4), width (4), height (4), all big-endian.
    if (n < 24 || std::memcmp(p + 12, "IHDR", 4) != 0) return "PNG header is cut short";
    width = bigEndian(p + 16, 4);
    height = bigEndian(p + 20, 4);
    return {};
  }
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8) return "neither PNG nor JPEG";
  // JPEG: walk the marker segments up to the first start-of-frame (SOF0..SOF15 but DHT, JPG and DAC).
  std::size_t i = 2;
  while (i + 4 <= n) {
    if (p[i] != 0xFF) return "JPEG marker expected at byte " + std::to_string(i);
    const uint8_t marker = p[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) {  // no length field
      i += 2;
      continue;
    }
    const std::size_t length = bigEndian(p + i + 2, 2);
    if (length < 2) return "JPEG segment length " + std::to_string(length) + " is invalid";
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      if (i + 9 > n) return "JPEG frame header is cut short";
      height = bigEndian(p + i + 5, 2);
      width = bigEndian(p + i + 7, 2);
      return {};
    }
    if (marker == 0xD9 || marker == 0xDA) break;  // end of image / scan data before any frame header
    i += 2 + length;
  }
  return "JPEG has no frame header";
}

// Decodes a PNG/JPEG buffer after checking its promised size; empty on success, else the reason.
std::string decodeCompressed(const uint8_t* p, std::size_t n, int flags, cv::Mat& out) {
  out.release();
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max())) return std::to_string(n) + " bytes is absurd";
  uint64_t width = 0, height = 0;
  const std::string header = compressedImageSize(p, n, width, height);
  if (!header.empty()) return header;
  if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide)
    return "header promises " + std::to_string(width) + "x" + std::to_string(height) + " px (0 or more than " +
           std::to_string(kMaxImageSide) + " per side)";
  try {
    out = cv::imdecode(cv::Mat(1, static_cast<int>(n), CV_8UC1, const_cast<uint8_t*>(p)), flags);
  } catch (const cv::Exception& ex) {
    out.release();
    return std::string("cannot decode: ") + ex.what();
  }
  if (out.empty()) return "cannot decode (corrupt or truncated)";
  return checkDecodedSize(out);
}

// A fresh image of `width` x `height` pixels of `bytes_per_pixel`, rows packed (step = width * bytes_per_pixel).
void allocateImage(int width, int height, int bytes_per_pixel, const std::string& encoding, sensor_msgs::Image& out) {
  out.width = static_cast<uint32_t>(width);
  out.height = static_cast<uint32_t>(height);
  out.encoding = encoding;
  out.is_bigendian = false;
  out.step = static_cast<uint32_t>(width * bytes_per_pixel);
  out.data.resize(static_cast<std::size_t>(out.step) * out.height);
}

// The rows of a CV_32FC1 depth image in metres, refused with the reason when it is not one.
std::string checkMetres(const cv::Mat& depth_m) {
  if (depth_m.empty()) return "depth image is empty";
  if (depth_m.type() != CV_32FC1)
    return "depth image is not CV_32FC1 metres (type " + std::to_string(depth_m.type()) + ")";
  if (static_cast<uint64_t>(depth_m.cols) > kMaxImageSide || static_cast<uint64_t>(depth_m.rows) > kMaxImageSide)
    return "depth image size " + std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows) + " exceeds " +
           std::to_string(kMaxImageSide) + " px per side";
  return {};
}

}  // namespace

void modelToCameraInfo(const CameraModel& camera, sensor_msgs::CameraInfo& info) {
  info.width = static_cast<uint32_t>(std::max(0, camera.width));
  info.height = static_cast<uint32_t>(std::max(0, camera.height));
  info.distortion_model = "plumb_bob";
  info.D.assign(camera.distortion.begin(), camera.distortion.end());
  info.K = {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  // Full resolution, no region of interest: what the camera delivers.
  info.binning_x = info.binning_y = 0;
  info.roi = sensor_msgs::RegionOfInterest();
}

std::string metresToDepthImage(const cv::Mat& depth_m, const std::string& encoding, sensor_msgs::Image& out) {
  const std::string bad = checkMetres(depth_m);
  if (!bad.empty()) return bad;
  if (encoding == enc::TYPE_16UC1) {
    allocateImage(depth_m.cols, depth_m.rows, 2, enc::TYPE_16UC1, out);
    for (int r = 0; r < depth_m.rows; ++r) {
      const float* in = depth_m.ptr<float>(r);
      uint16_t* mm = reinterpret_cast<uint16_t*>(&out.data[static_cast<std::size_t>(r) * out.step]);
      for (int c = 0; c < depth_m.cols; ++c) {
        // REP-118: integer depth is millimetres, 0 = no measurement (also for what 16 bits cannot hold).
        const float value = std::round(in[c] * 1000.0f);
        mm[c] = value >= 1.0f && value <= 65535.0f ? static_cast<uint16_t>(value) : 0;
      }
    }
    return {};
  }
  if (encoding == enc::TYPE_32FC1) {
    allocateImage(depth_m.cols, depth_m.rows, 4, enc::TYPE_32FC1, out);
    const float no_measurement = std::numeric_limits<float>::quiet_NaN();
    for (int r = 0; r < depth_m.rows; ++r) {
      const float* in = depth_m.ptr<float>(r);
      float* m = reinterpret_cast<float*>(&out.data[static_cast<std::size_t>(r) * out.step]);
      for (int c = 0; c < depth_m.cols; ++c) m[c] = std::isfinite(in[c]) && in[c] > 0.0f ? in[c] : no_measurement;
    }
    return {};
  }
  return "depth encoding '" + encoding + "' cannot be written (16UC1 [mm] or 32FC1 [m])";
}

void baseOdometryToMsg(const BaseOdometry& base, nav_msgs::Odometry& out) {
  out.pose.pose.position.x = base.x;
  out.pose.pose.position.y = base.y;
  out.pose.pose.position.z = 0.0;
  out.pose.pose.orientation.x = out.pose.pose.orientation.y = 0.0;
  out.pose.pose.orientation.z = std::sin(0.5 * base.theta);
  out.pose.pose.orientation.w = std::cos(0.5 * base.theta);
  // Planar wheel odometry: x, y and yaw are measured, z, roll and pitch are fixed by the floor.
  const double variances[6] = {1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-3};
  out.pose.covariance.fill(0.0);
  for (int i = 0; i < 6; ++i) out.pose.covariance[i * 7] = variances[i];
  out.twist = geometry_msgs::TwistWithCovariance();
}

std::string bgrToImage(const cv::Mat& bgr, const std::string& encoding, sensor_msgs::Image& out) {
  if (bgr.empty()) return "colour image is empty";
  if (bgr.type() != CV_8UC3) return "colour image is not CV_8UC3 BGR (type " + std::to_string(bgr.type()) + ")";
  if (static_cast<uint64_t>(bgr.cols) > kMaxImageSide || static_cast<uint64_t>(bgr.rows) > kMaxImageSide)
    return "colour image size " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " exceeds " +
           std::to_string(kMaxImageSide) + " px per side";
  if (encoding != enc::BGR8 && encoding != enc::RGB8)
    return "colour encoding '" + encoding + "' cannot be written (bgr8 or rgb8)";
  allocateImage(bgr.cols, bgr.rows, 3, encoding, out);
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, out.data.data(), out.step);
  if (encoding == enc::RGB8)
    cv::cvtColor(bgr, view, cv::COLOR_BGR2RGB);
  else
    bgr.copyTo(view);
  return {};
}

std::string colourToBgr(const sensor_msgs::Image& msg, cv::Mat& bgr) {
  const std::string& e = msg.encoding;
  int channels = 0, code = -1;
  if (e == enc::BGR8)
    channels = 3;
  else if (e == enc::RGB8)
    channels = 3, code = cv::COLOR_RGB2BGR;
  else if (e == enc::MONO8)
    channels = 1, code = cv::COLOR_GRAY2BGR;
  else if (e == enc::BGRA8)
    channels = 4, code = cv::COLOR_BGRA2BGR;
  else if (e == enc::RGBA8)
    channels = 4, code = cv::COLOR_RGBA2BGR;
  else
    return "colour encoding '" + e + "' is not supported (bgr8, rgb8, mono8, bgra8, rgba8)";
  const std::string layout = checkLayout(msg, channels, 1);
  if (!layout.empty()) return "colour image: " + layout;
  const cv::Mat view = wrap(msg, CV_8UC(channels));
  if (code < 0) {
    bgr = view;
  } else {
    // A fresh buffer: `bgr` may still alias an earlier message's memory.
    bgr = cv::Mat();
    cv::cvtColor(view, bgr, code);
  }
  return {};
}

std::string depthToMetres(const sensor_msgs::Image& msg, cv::Mat& depth_m) {
  const std::string& e = msg.encoding;
  DepthEncoding encoding;
  encoding.depth_scale = 1000.0;  // REP-118: integer depth is millimetres
  int type = -1;
  if (e == enc::TYPE_16UC1 || e == enc::MONO16)
    type = CV_16UC1;
  else if (e == enc::TYPE_32FC1)
    type = CV_32FC1;
  else
    return "depth encoding '" + e + "' is not supported (16UC1 [mm], mono16 [mm], 32FC1 [m])";
  const std::string layout = checkLayout(msg, type == CV_16UC1 ? 2 : 4, type == CV_16UC1 ? 2 : 4);
  if (!layout.empty()) return "depth image: " + layout;
  cv::Mat raw = wrap(msg, type);
  if (msg.is_bigendian) {
    // Rare (no Kinect driver does it) but cheap to honour.
    cv::Mat swapped = raw.clone();
    for (int r = 0; r < swapped.rows; ++r) {
      uint8_t* p = swapped.ptr<uint8_t>(r);
      const int size = type == CV_16UC1 ? 2 : 4;
      for (int c = 0; c < swapped.cols; ++c, p += size) std::reverse(p, p + size);
    }
    raw = swapped;
  }
  return convertDepthToMetres(raw, encoding, depth_m);
}

std::string compressedColourToBgr(const sensor_msgs::CompressedImage& msg, cv::Mat& bgr) {
  if (msg.data.empty()) return "compressed colour image is empty";
  const std::string error = decodeCompressed(msg.data.data(), msg.data.size(), cv::IMREAD_COLOR, bgr);
  if (!error.empty()) {
    bgr.release();
    return "compressed colour image (format '" + msg.format + "'): " + error;
  }
  return {};
}

std::string compressedDepthToMetres(const sensor_msgs::CompressedImage& msg, cv::Mat& depth_m) {
  const uint8_t* data = msg.data.data();
  std::size_t size = msg.data.size();
  if (msg.format.find("32FC1") != std::string::npos)
    return "compressed depth format '" + msg.format + "' is not supported (16UC1 PNG [mm] only)";
  // compressed_depth_image_transport puts a 12-byte configuration header before the PNG.
  if (!isPng(data, size) && size > 12 && isPng(data + 12, size - 12)) data += 12, size -= 12;
  if (!isPng(data, size)) return "compressed depth image is not a PNG (format '" + msg.format + "')";
  cv::Mat raw;
  const std::string error = decodeCompressed(data, size, cv::IMREAD_UNCHANGED, raw);
  if (!error.empty()) {
    depth_m.release();
    return "compressed depth image: " + error;
  }
  if (raw.type() != CV_16UC1) {
    depth_m.release();
    return "compressed depth image decodes to " + std::to_string(raw.channels()) + " channel(s) of " +
           std::to_string(8 * static_cast<int>(raw.elemSize1())) + " bits, expected one 16-bit channel [mm]";
  }
  DepthEncoding encoding;
  encoding.depth_scale = 1000.0;
  return convertDepthToMetres(raw, encoding, depth_m);
}

std::string cameraInfoToModel(const sensor_msgs::CameraInfo& info, CameraModel& camera) {
  if (info.width == 0 || info.height == 0 || info.width > kMaxImageSide || info.height > kMaxImageSide)
    return "camera_info size " + std::to_string(info.width) + "x" + std::to_string(info.height) + " is outside 1.." +
           std::to_string(kMaxImageSide) + " px per side";
  // K is row-major [fx s cx; 0 fy cy; 0 0 1]: a last row other than (0 0 1) is not a pinhole camera matrix.
  if (info.K[6] != 0.0 || info.K[7] != 0.0 || info.K[8] != 1.0) return "camera_info K's last row is not (0 0 1)";
  CameraModel c;
  c.width = static_cast<int>(info.width);
  c.height = static_cast<int>(info.height);
  c.fx = info.K[0];
  c.fy = info.K[4];
  c.cx = info.K[2];
  c.cy = info.K[5];
  if (!info.D.empty() && info.distortion_model != "plumb_bob" && info.distortion_model != "rational_polynomial")
    return "camera_info distortion model '" + info.distortion_model + "' is not supported (plumb_bob)";
  for (std::size_t i = 0; i < info.D.size() && i < c.distortion.size(); ++i) c.distortion[i] = info.D[i];
  const std::string error = c.validate();
  if (!error.empty()) return "camera_info: " + error;
  camera = c;
  return {};
}

void toMsg(const FrameFeatures& in, kinect_vo_msgs::FeatureFrame& out) {
  out.width = static_cast<uint32_t>(in.camera.width);
  out.height = static_cast<uint32_t>(in.camera.height);
  out.fx = in.camera.fx;
  out.fy = in.camera.fy;
  out.cx = in.camera.cx;
  out.cy = in.camera.cy;
  for (std::size_t i = 0; i < out.distortion.size(); ++i) out.distortion[i] = in.camera.distortion[i];

  const FeatureSet& f = in.features;
  out.keypoints.resize(f.keypoints.size());
  for (std::size_t i = 0; i < f.keypoints.size(); ++i) {
    const cv::KeyPoint& k = f.keypoints[i];
    kinect_vo_msgs::Keypoint& m = out.keypoints[i];
    m.x = k.pt.x;
    m.y = k.pt.y;
    m.size = k.size;
    m.angle = k.angle;
    m.response = k.response;
    m.octave = k.octave;
  }
  out.points.resize(f.points.size());
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    out.points[i].x = f.points[i].x();
    out.points[i].y = f.points[i].y();
    out.points[i].z = f.points[i].z();
  }
  out.detected = static_cast<uint32_t>(std::max(0, f.detected));
  const cv::Mat& d = f.descriptors;
  if (d.empty()) {
    out.descriptor_rows = out.descriptor_cols = 0;
    out.descriptors.clear();
  } else {
    const cv::Mat packed = d.isContinuous() ? d : d.clone();
    out.descriptor_rows = static_cast<uint32_t>(packed.rows);
    out.descriptor_cols = static_cast<uint32_t>(packed.cols * packed.elemSize());
    out.descriptors.assign(packed.data, packed.data + packed.total() * packed.elemSize());
  }
  out.mask_ms = static_cast<float>(in.stage_ms[kStageMask]);
  out.contrast_ms = static_cast<float>(in.stage_ms[kStageContrast]);
  out.cloud_ms = static_cast<float>(in.stage_ms[kStageCloud]);
  out.features_ms = static_cast<float>(in.stage_ms[kStageFeatures]);
  out.mask_fraction = static_cast<float>(in.mask_fraction);
  out.clahe_applied = in.clahe_applied;
  out.problem = in.problem;
  out.rejected = in.rejected;
}

std::string fromMsg(const kinect_vo_msgs::FeatureFrame& in, FrameFeatures& out) {
  const std::size_t n = in.keypoints.size();
  // A front-end keeps a few thousand features of at most 64-byte descriptors; far more is not a frame.
  constexpr std::size_t kMaxFeatures = 1000000;
  constexpr uint32_t kMaxDescriptorBytes = 1024;
  if (n > kMaxFeatures)
    return "feature frame has " + std::to_string(n) + " keypoints (more than " + std::to_string(kMaxFeatures) + ")";
  if (in.descriptor_cols > kMaxDescriptorBytes)
    return "feature frame descriptors are " + std::to_string(in.descriptor_cols) + " bytes wide (more than " +
           std::to_string(kMaxDescriptorBytes) + ")";
  if (in.points.size() != n || in.descriptor_rows != n)
    return "feature frame is inconsistent: " + std::to_string(n) + " keypoints, " + std::to_string(in.points.size()) +
           " points, " + std::to_string(in.descriptor_rows) + " descriptor rows";
  if (static_cast<uint64_t>(in.descriptor_rows) * in.descriptor_cols != static_cast<uint64_t>(in.descriptors.size()))
    return "feature frame descriptors hold " + std::to_string(in.descriptors.size()) + " bytes, not " +
           std::to_string(in.descriptor_rows) + " x " + std::to_string(in.descriptor_cols);
  if (n > 0 && in.descriptor_cols == 0) return "feature frame descriptors have zero width";

  // Without features nothing is projected: a frame the front-end rejected carries no camera, only its reason.
  if (n > 0 && (in.width == 0 || in.height == 0 || in.width > kMaxImageSide || in.height > kMaxImageSide))
    return "feature frame image size " + std::to_string(in.width) + "x" + std::to_string(in.height) +
           " is outside 1.." + std::to_string(kMaxImageSide) + " px per side";
  CameraModel camera;
  camera.width = static_cast<int>(in.width);
  camera.height = static_cast<int>(in.height);
  camera.fx = in.fx;
  camera.fy = in.fy;
  camera.cx = in.cx;
  camera.cy = in.cy;
  for (std::size_t i = 0; i < in.distortion.size(); ++i) camera.distortion[i] = in.distortion[i];
  const std::string camera_error = n > 0 ? camera.validate() : std::string();
  if (!camera_error.empty()) return "feature frame camera: " + camera_error;

  out.stamp = in.header.stamp.toSec();
  out.camera = camera;

  FeatureSet& f = out.features;
  f.keypoints.resize(n);
  f.points.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const kinect_vo_msgs::Keypoint& k = in.keypoints[i];
    if (!std::isfinite(k.x) || !std::isfinite(k.y) || !std::isfinite(k.size) || !std::isfinite(k.angle) ||
        !std::isfinite(k.response))
      return "feature frame keypoint " + std::to_string(i) + " is not finite";
    if (k.octave < 0 || k.octave > 31)
      return "feature frame keypoint " + std::to_string(i) + " has octave " + std::to_string(k.octave) +
             " (outside 0..31)";
    f.keypoints[i] = cv::KeyPoint(k.x, k.y, k.size, k.angle, k.response, k.octave);
    const geometry_msgs::Point32& p = in.points[i];
    f.points[i] = Eigen::Vector3f(p.x, p.y, p.z);
    if (!f.points[i].allFinite()) return "feature frame point " + std::to_string(i) + " is not finite";
    // Features carry measured depth: z <= 0 would project to an infinite pixel.
    if (!(p.z > 0.0f) || p.z > kMaxPointDepth)
      return "feature frame point " + std::to_string(i) + " has depth z = " + std::to_string(p.z) +
             " m (outside 0 < z <= " + std::to_string(static_cast<int>(kMaxPointDepth)) + " m)";
    if (std::fabs(p.x) > kMaxPointDepth || std::fabs(p.y) > kMaxPointDepth)
      return "feature frame point " + std::to_string(i) + " lies absurdly far off the optical axis";
  }
  f.detected = static_cast<int>(in.detected);
  if (n == 0) {
    f.descriptors.release();
  } else {
    f.descriptors.create(static_cast<int>(n), static_cast<int>(in.descriptor_cols), CV_8UC1);
    std::memcpy(f.descriptors.data, in.descriptors.data(), in.descriptors.size());
  }
  out.cloud.release();
  out.stage_ms.fill(0.0);
  out.stage_ms[kStageMask] = in.mask_ms;
  out.stage_ms[kStageContrast] = in.contrast_ms;
  out.stage_ms[kStageCloud] = in.cloud_ms;
  out.stage_ms[kStageFeatures] = in.features_ms;
  out.mask_fraction = in.mask_fraction;
  out.clahe_applied = in.clahe_applied;
  out.problem = in.problem;
  out.rejected = in.rejected;
  return {};
}

namespace {

// float32 x y z from offset 0, nothing else: point_step 12, the layout the map server reads without a copy.
void setXyzFields(sensor_msgs::PointCloud2Modifier& modifier) {
  modifier.setPointCloud2Fields(3, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32);
}

}  // namespace

void cloudToMsg(const cv::Mat& cloud, sensor_msgs::PointCloud2& out) {
  sensor_msgs::PointCloud2Modifier modifier(out);
  setXyzFields(modifier);
  out.is_bigendian = false;
  out.is_dense = false;
  const bool usable = cloud.type() == CV_32FC3 && !cloud.empty();
  modifier.resize(usable ? static_cast<std::size_t>(cloud.rows) * cloud.cols : 0);
  // resize() makes an unorganised cloud (height 1): the image's rows and columns make it organised again.
  out.height = usable ? static_cast<uint32_t>(cloud.rows) : 0;
  out.width = usable ? static_cast<uint32_t>(cloud.cols) : 0;
  out.row_step = out.point_step * out.width;
  if (!usable) return;
  // Iterators rather than a row memcpy: measured 0.37 against 0.18 ms per 640x480 cloud, too little to pay
  // for a second, hand-written idea of the layout.
  sensor_msgs::PointCloud2Iterator<float> x(out, "x"), y(out, "y"), z(out, "z");
  for (int r = 0; r < cloud.rows; ++r) {
    const cv::Vec3f* p = cloud.ptr<cv::Vec3f>(r);
    for (int c = 0; c < cloud.cols; ++c, ++x, ++y, ++z) {
      *x = p[c][0];
      *y = p[c][1];
      *z = p[c][2];
    }
  }
}

void landmarksToMsg(const LandmarkMap& map, const Eigen::Isometry3d& fixed_T_world, sensor_msgs::PointCloud2& out) {
  sensor_msgs::PointCloud2Modifier modifier(out);
  modifier.setPointCloud2Fields(4, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32,
                                "z", 1, sensor_msgs::PointField::FLOAT32, "observations", 1,
                                sensor_msgs::PointField::FLOAT32);
  out.is_bigendian = false;
  out.is_dense = true;
  modifier.resize(map.landmarkCount());
  const Eigen::Matrix3f r = fixed_T_world.linear().cast<float>();
  const Eigen::Vector3f t = fixed_T_world.translation().cast<float>();
  sensor_msgs::PointCloud2Iterator<float> x(out, "x"), y(out, "y"), z(out, "z"), observations(out, "observations");
  std::size_t written = 0;
  for (const Landmark& l : map.landmarks()) {
    if (!l.alive()) continue;           // culled slots are not counted in landmarkCount()
    if (written++ == out.width) break;  // never beyond the count the cloud was sized for
    const Eigen::Vector3f q = r * l.position + t;
    *x = q.x();
    *y = q.y();
    *z = q.z();
    *observations = static_cast<float>(l.observations);
    ++x, ++y, ++z, ++observations;
  }
}

uint8_t stateToMsg(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return kinect_vo_msgs::VoStatus::TRACKING;
    case TrackingState::kStatic:
      return kinect_vo_msgs::VoStatus::STATIC;
    case TrackingState::kLost:
      return kinect_vo_msgs::VoStatus::LOST;
    case TrackingState::kRecovered:
      return kinect_vo_msgs::VoStatus::RECOVERED;
    case TrackingState::kRejected:
      return kinect_vo_msgs::VoStatus::REJECTED;
  }
  return kinect_vo_msgs::VoStatus::LOST;
}

void toMsg(const FrameResult& in, kinect_vo_msgs::VoStatus& out) {
  out.state = stateToMsg(in.state);
  out.state_name = toString(in.state);
  out.reason = in.reason;
  out.features = in.features;
  out.model_size = in.model_size;
  out.matches = in.matches;
  out.inliers = in.inliers;
  out.iterations = in.iterations;
  out.mask_fraction = static_cast<float>(in.mask_fraction);
  out.clahe_applied = in.clahe_applied;
  out.mask_ms = static_cast<float>(in.stage_ms[kStageMask]);
  out.contrast_ms = static_cast<float>(in.stage_ms[kStageContrast]);
  out.cloud_ms = static_cast<float>(in.stage_ms[kStageCloud]);
  out.features_ms = static_cast<float>(in.stage_ms[kStageFeatures]);
  out.local_model_ms = static_cast<float>(in.stage_ms[kStageLocalModel]);
  out.match_ms = static_cast<float>(in.stage_ms[kStageMatch]);
  out.ransac_ms = static_cast<float>(in.stage_ms[kStageRansac]);
  out.integrate_ms = static_cast<float>(in.stage_ms[kStageIntegrate]);
  double total = 0.0;
  for (double ms : in.stage_ms) total += ms;
  out.total_ms = static_cast<float>(total);
}

namespace {

std::string toIsometry(double x, double y, double z, double qx, double qy, double qz, double qw,
                       Eigen::Isometry3d& out) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return "translation is not finite";
  if (std::fabs(x) > kMaxTranslation || std::fabs(y) > kMaxTranslation || std::fabs(z) > kMaxTranslation)
    return "translation exceeds " + std::to_string(static_cast<long>(kMaxTranslation)) + " m";
  if (!std::isfinite(qx) || !std::isfinite(qy) || !std::isfinite(qz) || !std::isfinite(qw))
    return "rotation is not finite";
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  const double norm = q.norm();
  if (!(std::fabs(norm - 1.0) <= kQuaternionNormTolerance))
    return "rotation quaternion has length " + std::to_string(norm) + " (not within " +
           std::to_string(kQuaternionNormTolerance) + " of 1)";
  out = Eigen::Isometry3d::Identity();
  out.linear() = q.normalized().toRotationMatrix();
  out.translation() = Eigen::Vector3d(x, y, z);
  return {};
}

}  // namespace

std::string fromMsg(const geometry_msgs::Pose& in, Eigen::Isometry3d& out) {
  Eigen::Isometry3d result;
  const std::string error = toIsometry(in.position.x, in.position.y, in.position.z, in.orientation.x, in.orientation.y,
                                       in.orientation.z, in.orientation.w, result);
  if (!error.empty()) return "pose: " + error;
  out = result;
  return {};
}

std::string fromMsg(const geometry_msgs::Transform& in, Eigen::Isometry3d& out) {
  Eigen::Isometry3d result;
  const std::string error = toIsometry(in.translation.x, in.translation.y, in.translation.z, in.rotation.x,
                                       in.rotation.y, in.rotation.z, in.rotation.w, result);
  if (!error.empty()) return "transform: " + error;
  out = result;
  return {};
}

bool toMsg(const Eigen::Isometry3d& in, geometry_msgs::Pose& out) {
  if (!in.matrix().allFinite()) return false;
  const Eigen::Quaterniond q = Eigen::Quaterniond(in.linear()).normalized();
  out.position.x = in.translation().x();
  out.position.y = in.translation().y();
  out.position.z = in.translation().z();
  out.orientation.x = q.x();
  out.orientation.y = q.y();
  out.orientation.z = q.z();
  out.orientation.w = q.w();
  return true;
}

// ---- The back-end (keyframe graph, status counters, rviz markers) -----------------------------------------------

namespace {

uint32_t saturated32(std::size_t n) {
  return static_cast<uint32_t>(std::min<std::size_t>(n, std::numeric_limits<uint32_t>::max()));
}

geometry_msgs::Point toPoint(const Eigen::Vector3d& p) {
  geometry_msgs::Point out;
  out.x = p.x();
  out.y = p.y();
  out.z = p.z();
  return out;
}

// Index of `id` in the ascending `ids`, or -1.
std::ptrdiff_t indexOf(const std::vector<std::int64_t>& ids, std::int64_t id) {
  const auto it = std::lower_bound(ids.begin(), ids.end(), id);
  return it != ids.end() && *it == id ? it - ids.begin() : -1;
}

visualization_msgs::Marker marker(const std_msgs::Header& header, const std::string& ns, int32_t type, double width,
                                  float r, float g, float b) {
  visualization_msgs::Marker m;
  m.header = header;
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;  // rviz refuses a marker whose orientation is all zero
  m.scale.x = m.scale.y = m.scale.z = width;
  m.color.r = r;
  m.color.g = g;
  m.color.b = b;
  m.color.a = 1.0f;
  return m;
}

}  // namespace

void toMsg(const BackendStatus& in, kinect_vo_msgs::VoStatus& out) {
  out.backend_keyframes = saturated32(in.keyframes);
  out.loops_found = saturated32(in.loops_found);
  out.loops_accepted = saturated32(in.loops_accepted);
  out.loops_rejected = saturated32(in.loops_rejected);
  out.graph_revision = in.revision;
  out.loop_query_ms = static_cast<float>(in.last_query_ms);
  out.optimise_ms = static_cast<float>(in.last_optimise_ms);
}

std::string toMsg(const BackendSnapshot& in, kinect_vo_msgs::KeyframeGraph& out) {
  const std::size_t n = in.ids.size();
  if (in.stamps.size() != n || in.corrected.size() != n)
    return "keyframe graph: " + std::to_string(n) + " ids, " + std::to_string(in.stamps.size()) + " stamps and " +
           std::to_string(in.corrected.size()) + " poses";
  if (!std::is_sorted(in.ids.begin(), in.ids.end()) || std::adjacent_find(in.ids.begin(), in.ids.end()) != in.ids.end())
    return "keyframe graph: the ids do not ascend";
  kinect_vo_msgs::KeyframeGraph result;
  result.poses.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(in.stamps[i]) || !toMsg(in.corrected[i], result.poses[i]))
      return "keyframe graph: keyframe " + std::to_string(in.ids[i]) + " has a non-finite stamp or pose";
  if (!toMsg(in.correction, result.correction)) return "keyframe graph: the correction is not finite";
  for (const auto& loop : in.loops) {
    if (indexOf(in.ids, loop.first) < 0 || indexOf(in.ids, loop.second) < 0)
      return "keyframe graph: loop " + std::to_string(loop.first) + " - " + std::to_string(loop.second) +
             " reaches a keyframe the graph does not hold";
    result.loop_from.push_back(loop.first);
    result.loop_to.push_back(loop.second);
  }
  result.revision = in.revision;
  result.ids = in.ids;
  result.stamps = in.stamps;
  out.revision = result.revision;
  out.ids.swap(result.ids);
  out.stamps.swap(result.stamps);
  out.poses.swap(result.poses);
  out.correction = result.correction;
  out.loop_from.swap(result.loop_from);
  out.loop_to.swap(result.loop_to);
  return {};
}

void loopMarkersToMsg(const BackendSnapshot& in, const std_msgs::Header& header, visualization_msgs::MarkerArray& out) {
  const std::size_t n = std::min(in.ids.size(), in.corrected.size());
  visualization_msgs::Marker keyframes =
      marker(header, "keyframes", visualization_msgs::Marker::SPHERE_LIST, 0.03, 0.2f, 0.6f, 1.0f);
  std::vector<bool> finite(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = in.corrected[i].translation();
    finite[i] = in.corrected[i].matrix().allFinite();
    if (finite[i]) keyframes.points.push_back(toPoint(p));
  }
  visualization_msgs::Marker loops =
      marker(header, "loops", visualization_msgs::Marker::LINE_LIST, 0.015, 1.0f, 0.85f, 0.0f);
  const std::vector<std::int64_t> ids(in.ids.begin(), in.ids.begin() + static_cast<std::ptrdiff_t>(n));
  for (const auto& loop : in.loops) {
    const std::ptrdiff_t a = indexOf(ids, loop.first), b = indexOf(ids, loop.second);
    if (a < 0 || b < 0 || !finite[static_cast<std::size_t>(a)] || !finite[static_cast<std::size_t>(b)]) continue;
    loops.points.push_back(toPoint(in.corrected[static_cast<std::size_t>(a)].translation()));
    loops.points.push_back(toPoint(in.corrected[static_cast<std::size_t>(b)].translation()));
  }
  out.markers.clear();
  for (visualization_msgs::Marker* m : {&keyframes, &loops}) {
    if (m->points.empty()) m->action = visualization_msgs::Marker::DELETE;
    out.markers.push_back(std::move(*m));
  }
}

// ---- Camera drivers and viewer images (the Kinect driver nodelet, the front-end's features image) ------------

std::string packedToImage(std::vector<uint8_t>&& data, uint32_t width, uint32_t height, const std::string& encoding,
                          sensor_msgs::Image& out) {
  int bytes_per_pixel = 0;
  if (encoding == enc::RGB8 || encoding == enc::BGR8)
    bytes_per_pixel = 3;
  else if (encoding == enc::MONO8)
    bytes_per_pixel = 1;
  else if (encoding == enc::TYPE_16UC1 || encoding == enc::MONO16)
    bytes_per_pixel = 2;
  else if (encoding == enc::TYPE_32FC1)
    bytes_per_pixel = 4;
  else
    return "encoding '" + encoding + "' is not supported (rgb8, bgr8, mono8, 16UC1, mono16, 32FC1)";
  if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide)
    return "image size " + std::to_string(width) + "x" + std::to_string(height) + " is empty or exceeds " +
           std::to_string(kMaxImageSide) + " px per side";
  const uint64_t step = static_cast<uint64_t>(width) * static_cast<uint64_t>(bytes_per_pixel);
  if (static_cast<uint64_t>(data.size()) != step * height)
    return "buffer holds " + std::to_string(data.size()) + " bytes, " + encoding + " " + std::to_string(width) + "x" +
           std::to_string(height) + " is " + std::to_string(step * height);
  out.width = width;
  out.height = height;
  out.encoding = encoding;
  out.is_bigendian = 0;
  out.step = static_cast<uint32_t>(step);
  out.data = std::move(data);
  return {};
}

std::string featuresImageToMsg(const cv::Mat& bgr, const std::vector<cv::KeyPoint>& keypoints,
                               sensor_msgs::Image& out) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return "features image: the colour image is empty or not CV_8UC3";
  out.height = static_cast<uint32_t>(bgr.rows);
  out.width = static_cast<uint32_t>(bgr.cols);
  out.encoding = enc::BGR8;
  out.is_bigendian = 0;
  out.step = out.width * 3;
  out.data.resize(static_cast<std::size_t>(out.step) * out.height);
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, out.data.data(), out.step);
  bgr.copyTo(view);
  for (const cv::KeyPoint& k : keypoints)
    cv::circle(view, k.pt, std::max(2, cvRound(k.size / 4)), cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
  return {};
}

}  // namespace convert
}  // namespace kinect_vo
