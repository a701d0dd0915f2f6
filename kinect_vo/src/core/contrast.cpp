#include "kinect_vo/contrast.h"

namespace kinect_vo {

ContrastEnhancer::ContrastEnhancer(const ContrastParams& params)
    : params_(params),
      clahe_(cv::createCLAHE(params.clip_limit, cv::Size(params.tile_grid, params.tile_grid))) {
  // OpenCV fills its process-wide CIELAB tables on the first BGR -> Lab conversion: about 110 ms of CPU here,
  // which made the first frame's CLAHE take 110-600 ms and the frames after it be dropped at 30 Hz (the
  // thesis's warm-up, measured). One 8x8 conversion now moves that cost out of the first frame.
  if (params_.mode != ClaheMode::kOff) {
    const cv::Mat bgr(8, 8, CV_8UC3, cv::Scalar(40, 120, 200));
    cv::cvtColor(bgr, lab_, cv::COLOR_BGR2Lab);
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
  // Detection runs on L itself, so there is no conversion back to BGR.
  cv::cvtColor(bgr, lab_, cv::COLOR_BGR2Lab);
  cv::split(lab_, channels_);
  clahe_->apply(channels_[0], gray);
  return true;
}

}  // namespace kinect_vo
