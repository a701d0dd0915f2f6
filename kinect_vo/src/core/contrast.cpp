#include "kinect_vo/contrast.h"

namespace kinect_vo {

ContrastEnhancer::ContrastEnhancer(const ContrastParams& params)
    : params_(params),
      clahe_(cv::createCLAHE(params.clip_limit, cv::Size(params.tile_grid, params.tile_grid))) {}

bool ContrastEnhancer::apply(const cv::Mat& bgr, cv::Mat& gray) {
  bool use_clahe = params_.mode == ClaheMode::kOn;
  if (params_.mode == ClaheMode::kAuto)
    use_clahe = last_feature_count_ < 0 || last_feature_count_ < params_.auto_min_features;
  if (!use_clahe) {
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    return false;
  }
  // Detection runs on L itself, so there is no conversion back to BGR.
  cv::cvtColor(bgr, lab_, cv::COLOR_BGR2Lab);
  cv::split(lab_, channels_);
  clahe_->apply(channels_[0], gray);
  return true;
}

}  // namespace kinect_vo
