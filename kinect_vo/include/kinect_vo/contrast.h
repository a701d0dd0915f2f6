#pragma once
// Contrast enhancement before detection: CLAHE on the L channel of CIELAB.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace kinect_vo {

enum class ClaheMode {
  kOff,   ///< plain grey image
  kOn,    ///< CLAHE on L for every frame
  kAuto,  ///< CLAHE only while the previous frame's feature count was below a threshold
};

struct ContrastParams {
  ClaheMode mode = ClaheMode::kOn;
  double clip_limit = 3.0;  ///< CLAHE contrast limit [-] (per-tile histogram clip, OpenCV's unit)
  int tile_grid = 8;        ///< CLAHE tiles per image side [-]
  /// kAuto switches CLAHE on while the last frame had fewer features than this [-].
  int auto_min_features = 300;
};

/// CIELAB L of an 8-bit BGR image into `lightness` (CV_8UC1, L * 255 / 100), bit for bit what
/// cv::cvtColor(COLOR_BGR2Lab) gives in its first channel, at a fraction of its cost: a and b are never
/// computed. Other input types go through cvtColor.
void bgrToLightness(const cv::Mat& bgr, cv::Mat& lightness);
/// True when bgrToLightness uses its own tables: they are checked against this OpenCV's conversion once per
/// process (on every grey, every channel sweep and 64k random colours); a mismatch (another OpenCV's
/// arithmetic) makes bgrToLightness fall back to the full cvtColor.
bool lightnessTablesMatchOpenCv();

/// Turns a BGR image into the 8-bit single-channel image that features are detected on.
/// Keeps its CLAHE object and buffers between frames (no per-frame allocation).
class ContrastEnhancer {
 public:
  explicit ContrastEnhancer(const ContrastParams& params = ContrastParams());

  /// Writes the detection image into `gray` (CV_8UC1). Returns true when CLAHE was applied.
  bool apply(const cv::Mat& bgr, cv::Mat& gray);

  /// Tells kAuto mode how many features the last frame yielded [-].
  void reportFeatureCount(int count) { last_feature_count_ = count; }

  const ContrastParams& params() const { return params_; }

 private:
  ContrastParams params_;
  cv::Ptr<cv::CLAHE> clahe_;
  cv::Mat lightness_;
  int last_feature_count_ = -1;  // -1: no frame yet, so kAuto starts with CLAHE on
};

}  // namespace kinect_vo
