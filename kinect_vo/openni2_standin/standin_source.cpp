#include "standin_source.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <opencv2/imgproc.hpp>

namespace kinect_vo {
namespace standin {

namespace {

std::string env(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

double envNumber(const char* name, double fallback) {
  const std::string text = env(name);
  if (text.empty()) return fallback;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  return (end && *end == '\0' && std::isfinite(value)) ? value : fallback;
}

}  // namespace

StandinConfig StandinConfig::fromEnvironment() {
  StandinConfig c;
  c.dataset = env("KINECT_STANDIN_DATASET");
  const std::string loop = env("KINECT_STANDIN_LOOP");
  c.loop = !(loop == "0" || loop == "false" || loop == "off" || loop == "no");
  c.fps = envNumber("KINECT_STANDIN_FPS", c.fps);
  if (!(c.fps > 0.0 && c.fps <= 120.0)) c.fps = 30.0;
  c.depth_delay = envNumber("KINECT_STANDIN_DEPTH_DELAY_MS", c.depth_delay * 1e3) * 1e-3;
  c.unplug_file = env("KINECT_STANDIN_UNPLUG_FILE");
  c.unplug_at = envNumber("KINECT_STANDIN_UNPLUG_AT", c.unplug_at);
  c.unplug_for = envNumber("KINECT_STANDIN_UNPLUG_FOR", c.unplug_for);
  c.corrupt_every = static_cast<int>(envNumber("KINECT_STANDIN_CORRUPT_EVERY", 0));
  c.cache_frames = static_cast<int>(envNumber("KINECT_STANDIN_CACHE", c.cache_frames));
  c.colour_lag = std::max(0.0, envNumber("KINECT_STANDIN_COLOUR_LAG_MS", 0.0)) * 1e-3;
  c.depth_lag = std::max(0.0, envNumber("KINECT_STANDIN_DEPTH_LAG_MS", 0.0)) * 1e-3;
  return c;
}

std::string StandinConfig::describe() const {
  std::ostringstream s;
  s << "dataset '" << dataset << "', " << fps << " Hz, loop " << (loop ? "on" : "off") << ", depth "
    << depth_delay * 1e3 << " ms after colour";
  if (!unplug_file.empty()) s << ", unplugged while '" << unplug_file << "' exists";
  if (colour_lag > 0.0) s << ", colour up to " << colour_lag * 1e3 << " ms late";
  if (depth_lag > 0.0) s << ", depth up to " << depth_lag * 1e3 << " ms late";
  if (unplug_at >= 0.0) s << ", unplugged at " << unplug_at << " s for " << unplug_for << " s";
  if (corrupt_every > 0) s << ", every " << corrupt_every << "th frame corrupt";
  return s.str();
}

SourceFrame SyntheticScene::render(std::size_t index, bool registered) {
  SourceFrame f;
  // Colour: a dark background with a coarse texture (so feature detectors find corners), a white box.
  f.rgb.create(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y) {
    auto* row = f.rgb.ptr<cv::Vec3b>(y);
    for (int x = 0; x < kWidth; ++x) {
      const bool cell = ((x / 40) + (y / 40)) % 2 == 0;
      const uchar g = cell ? 40 : 80;
      row[x] = cv::Vec3b(g, g, static_cast<uchar>(g + 20));
    }
  }
  const int left = boxLeft(index);
  const cv::Rect box(left, kBoxTop, kBoxWidth, kBoxBottom - kBoxTop);
  f.rgb(box).setTo(cv::Scalar(230, 230, 230));

  f.depth_mm.create(kHeight, kWidth, CV_16UC1);
  if (registered) {
    f.depth_mm.setTo(kBackgroundMm);
    f.depth_mm(box).setTo(kBoxMm);
  } else {
    // Seen from the depth camera: everything shifts right by fx * b / z, nearer things more.
    const int shift_bg = static_cast<int>(std::lround(kFx * kBaseline / (kBackgroundMm * 1e-3)));
    const int shift_box = static_cast<int>(std::lround(kFx * kBaseline / (kBoxMm * 1e-3)));
    f.depth_mm.setTo(0);
    f.depth_mm(cv::Rect(shift_bg, 0, kWidth - shift_bg, kHeight)).setTo(kBackgroundMm);
    f.depth_mm(cv::Rect(left + shift_box, kBoxTop, kBoxWidth, kBoxBottom - kBoxTop) & cv::Rect(0, 0, kWidth, kHeight))
        .setTo(kBoxMm);
  }
  return f;
}

FrameSource::~FrameSource() {
  stop_ = true;
  if (prefetch_.joinable()) prefetch_.join();
}

std::string FrameSource::open(const StandinConfig& config) {
  config_ = config;
  if (config.dataset.empty()) return "KINECT_STANDIN_DATASET is not set";
  const double fx = SyntheticScene::kFx;
  if (config.dataset == "synthetic") {
    synthetic_ = true;
    size_ = 40;  // one sweep of the box
    name_ = "synthetic";
    hfov_ = 2.0 * std::atan(0.5 * SyntheticScene::kWidth / fx);
    vfov_ = 2.0 * std::atan(0.5 * SyntheticScene::kHeight / fx);
    return {};
  }
  const std::string error = dataset_.open(config.dataset);
  if (!error.empty()) return error;
  if (dataset_.size() == 0) return "'" + config.dataset + "' has no frames";
  const CameraModel& camera = dataset_.info().camera;
  if (camera.width != SyntheticScene::kWidth || camera.height != SyntheticScene::kHeight) {
    return "'" + config.dataset + "' is " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
           ", a Kinect serves 640x480";
  }
  size_ = dataset_.size();
  name_ = dataset_.info().name.empty() ? config.dataset : dataset_.info().name;
  hfov_ = 2.0 * std::atan(0.5 * camera.width / camera.fx);
  vfov_ = 2.0 * std::atan(0.5 * camera.height / camera.fy);
  cache_.assign(size_, nullptr);
  const std::size_t ahead = std::min<std::size_t>(size_, static_cast<std::size_t>(std::max(0, config.cache_frames)));
  prefetch_ = std::thread([this, ahead] {
    for (std::size_t i = 0; i < ahead && !stop_; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (cache_[i]) continue;
      }
      std::string why;
      auto frame = decode(i, why);
      std::lock_guard<std::mutex> lock(mutex_);
      if (frame && !cache_[i]) cache_[i] = frame;
    }
  });
  return {};
}

std::shared_ptr<const SourceFrame> FrameSource::decode(std::size_t index, std::string& error) const {
  RgbdFrame frame;
  error = dataset_.load(index, frame);
  if (!error.empty()) return nullptr;
  if (frame.bgr.cols != SyntheticScene::kWidth || frame.bgr.rows != SyntheticScene::kHeight ||
      frame.depth.size() != frame.bgr.size()) {
    error = "frame " + std::to_string(index) + " is not 640x480";
    return nullptr;
  }
  auto out = std::make_shared<SourceFrame>();
  cv::cvtColor(frame.bgr, out->rgb, cv::COLOR_BGR2RGB);
  frame.depth.convertTo(out->depth_mm, CV_16UC1, 1000.0);  // [m] -> [mm], rounded; 0 stays 0
  return out;
}

std::shared_ptr<const SourceFrame> FrameSource::get(std::size_t index, bool registered) {
  if (index >= size_) return nullptr;
  if (synthetic_) {
    // Cheap to draw, but cached too so both streams of one frame share the images.
    std::lock_guard<std::mutex> lock(mutex_);
    if (cache_.size() != 2 * size_) cache_.assign(2 * size_, nullptr);
    auto& slot = cache_[2 * index + (registered ? 0 : 1)];
    if (!slot) slot = std::make_shared<SourceFrame>(SyntheticScene::render(index, registered));
    return slot;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (cache_[index]) return cache_[index];
  }
  std::string error;
  auto frame = decode(index, error);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!frame) {
    last_error_ = error;
    return nullptr;
  }
  const std::size_t cached = static_cast<std::size_t>(std::count_if(
      cache_.begin(), cache_.end(), [](const std::shared_ptr<const SourceFrame>& f) { return f != nullptr; }));
  if (!cache_[index] && cached < static_cast<std::size_t>(std::max(0, config_.cache_frames))) cache_[index] = frame;
  return frame;
}

std::string FrameSource::lastError() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_error_;
}

}  // namespace standin
}  // namespace kinect_vo
