#include "kinect_vo/contrast.h"

#include <array>
#include <cmath>
#include <cstdint>

namespace kinect_vo {

namespace {

// CIELAB L of 8-bit BGR as OpenCV's cvtColor(COLOR_BGR2Lab) computes it, from that conversion's documented
// fixed-point steps: sRGB linearisation to 255 * 8 steps, luminance Y = 0.212671 R + 0.715160 G + 0.072169 B
// with 12-bit weights, then L = 116 f(Y) - 16 (f the cube root, linear below (6/29)^3) scaled to 0..255.
// L depends on Y alone, and Y is a sum of one term per channel, so three 256-entry tables and one table over
// Y give L exactly, without computing a and b.
struct LightnessTables {
  std::array<std::int32_t, 256> blue{}, green{}, red{};  // weighted linearised channel [Y * 2^12]
  std::array<std::uint8_t, 2048> lightness{};            // L [0..255] by Y index (Y * 255 * 8)
  bool exact = false;  // matches this OpenCV's own conversion (checked once; else the full conversion is used)
};

constexpr int kXyzShift = 12, kGammaShift = 3;
constexpr int kMaxY = 255 * (1 << kGammaShift);  // Y index of white

// The channel tables are computed; the table over Y is read from OpenCV itself, one colour per Y index:
// OpenCV's cube root is its own (software float), and a last-bit difference from the C library's decides
// some L values that fall on a rounding boundary (Y index 324, L 119 or 120, found by the exhaustive test).
LightnessTables buildTables() {
  LightnessTables t;
  // The three weights of Y in 1/4096: 0.212671, 0.715160, 0.072169, rounded (871 + 2929 + 296 = 4096).
  const std::int32_t w_red = static_cast<std::int32_t>(std::lround(0.212671 * (1 << kXyzShift)));
  const std::int32_t w_green = static_cast<std::int32_t>(std::lround(0.715160 * (1 << kXyzShift)));
  const std::int32_t w_blue = static_cast<std::int32_t>(std::lround(0.072169 * (1 << kXyzShift)));
  for (int i = 0; i < 256; ++i) {
    // sRGB to linear, computed in double on a float input and rounded to float as OpenCV's table is, then
    // scaled to 255 * 8 steps.
    const float x = static_cast<float>(i) / 255.0f;
    const double xd = x;
    const float linear =
        static_cast<float>(xd <= 809.0 / 20000.0 ? xd / (323.0 / 25.0) : std::pow((xd + 0.055) / 1.055, 2.4));
    const int value = static_cast<int>(std::lrint(static_cast<float>(kMaxY) * linear));
    t.red[static_cast<std::size_t>(i)] = value * w_red;
    t.green[static_cast<std::size_t>(i)] = value * w_green;
    t.blue[static_cast<std::size_t>(i)] = value * w_blue;
  }
  // One colour for every Y index that some colour reaches (red outermost: a few red levels with all
  // blue-green pairs reach all of them; two indices near white are reached by none and never looked up),
  // converted by OpenCV.
  // Any colour that reaches an index will do, so the last one found is kept (no branch in the 2^24 loop).
  std::array<std::int32_t, kMaxY + 1> packed_colour_of_y;
  packed_colour_of_y.fill(-1);
  for (int r = 0; r < 256; ++r)
    for (int g = 0; g < 256; ++g) {
      const std::int32_t base =
          t.green[static_cast<std::size_t>(g)] + t.red[static_cast<std::size_t>(r)] + (1 << (kXyzShift - 1));
      for (int b = 0; b < 256; ++b)
        packed_colour_of_y[static_cast<std::size_t>((base + t.blue[static_cast<std::size_t>(b)]) >> kXyzShift)] =
            (r << 16) | (g << 8) | b;
    }
  std::array<cv::Vec3b, kMaxY + 1> colour_of_y;
  for (int y = 0; y <= kMaxY; ++y) {
    const std::int32_t packed = packed_colour_of_y[static_cast<std::size_t>(y)];
    // Unreached indices (their L is never read) take black.
    colour_of_y[static_cast<std::size_t>(y)] =
        packed < 0 ? cv::Vec3b(0, 0, 0) : cv::Vec3b(packed & 0xFF, (packed >> 8) & 0xFF, (packed >> 16) & 0xFF);
  }
  cv::Mat colours(1, kMaxY + 1, CV_8UC3, colour_of_y.data()), lab;
  cv::cvtColor(colours, lab, cv::COLOR_BGR2Lab);
  for (int y = 0; y <= kMaxY; ++y) t.lightness[static_cast<std::size_t>(y)] = lab.at<cv::Vec3b>(0, y)[0];
  t.exact = true;  // pending the check in tables()
  return t;
}

void lightnessByTables(const LightnessTables& t, const cv::Mat& bgr, cv::Mat& lightness) {
  lightness.create(bgr.size(), CV_8UC1);
  const std::int32_t round = 1 << (kXyzShift - 1);
  for (int r = 0; r < bgr.rows; ++r) {
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(r);
    std::uint8_t* out = lightness.ptr<std::uint8_t>(r);
    for (int c = 0; c < bgr.cols; ++c, in += 3) {
      out[c] =
          t.lightness[static_cast<std::size_t>((t.blue[in[0]] + t.green[in[1]] + t.red[in[2]] + round) >> kXyzShift)];
    }
  }
}

// The tables once per process, checked against OpenCV's conversion on every grey, every pure and mixed
// channel sweep and 64k random colours (the unit test compares all 16.7 million): a failed check (another
// OpenCV's arithmetic) leaves them unused.
const LightnessTables& tables() {
  static const LightnessTables checked = [] {
    LightnessTables t = buildTables();
    cv::Mat probe(1, 256 * 7 + 65536, CV_8UC3);
    int k = 0;
    for (int mix = 1; mix < 8; ++mix)
      for (int v = 0; v < 256; ++v, ++k)
        probe.at<cv::Vec3b>(0, k) = cv::Vec3b(mix & 1 ? v : 0, mix & 2 ? v : 0, mix & 4 ? v : 0);
    cv::Mat random = probe.colRange(k, probe.cols);
    cv::RNG(18).fill(random, cv::RNG::UNIFORM, 0, 256);
    cv::Mat lab, reference, ours;
    cv::cvtColor(probe, lab, cv::COLOR_BGR2Lab);
    cv::extractChannel(lab, reference, 0);
    lightnessByTables(t, probe, ours);
    t.exact = t.exact && cv::norm(reference, ours, cv::NORM_INF) == 0.0;
    return t;
  }();
  return checked;
}

}  // namespace

bool lightnessTablesMatchOpenCv() { return tables().exact; }

void bgrToLightness(const cv::Mat& bgr, cv::Mat& lightness) {
  const LightnessTables& t = tables();
  if (t.exact && bgr.type() == CV_8UC3) {
    lightnessByTables(t, bgr, lightness);
    return;
  }
  cv::Mat lab;
  cv::cvtColor(bgr, lab, cv::COLOR_BGR2Lab);
  cv::extractChannel(lab, lightness, 0);
}

ContrastEnhancer::ContrastEnhancer(const ContrastParams& params)
    : params_(params), clahe_(cv::createCLAHE(params.clip_limit, cv::Size(params.tile_grid, params.tile_grid))) {
  // The lightness tables are built and checked against OpenCV's CIELAB conversion once per process; that
  // check fills OpenCV's own CIELAB tables too (about 110 ms of CPU here, which made the first frame's CLAHE
  // take 110-600 ms and the frames after it be dropped at 30 Hz: the thesis's warm-up, measured). One 8x8
  // conversion moves both out of the first frame.
  if (params_.mode != ClaheMode::kOff) {
    const cv::Mat bgr(8, 8, CV_8UC3, cv::Scalar(40, 120, 200));
    bgrToLightness(bgr, lightness_);
  }
}

bool ContrastEnhancer::apply(const cv::Mat& bgr, cv::Mat& gray) {
  bool use_clahe = params_.mode == ClaheMode::kOn;
  if (params_.mode == ClaheMode::kAuto)
    use_clahe = last_feature_count_ < 0 || last_feature_count_ < params_.auto_min_features;
  if (!use_clahe) {
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    return false;
  }
  // Detection runs on L itself, so there is no conversion back to BGR; nor are a and b computed.
  bgrToLightness(bgr, lightness_);
  clahe_->apply(lightness_, gray);
  return true;
}

}  // namespace kinect_vo
