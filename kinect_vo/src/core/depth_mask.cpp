#include "kinect_vo/depth_mask.h"

#include <opencv2/imgproc.hpp>

namespace kinect_vo {

double buildDepthMask(const cv::Mat& depth_m, const DepthMaskParams& params, cv::Mat& mask) {
  CV_Assert(depth_m.type() == CV_32FC1);
  mask.create(depth_m.size(), CV_8UC1);
  const float lo = static_cast<float>(params.min_depth), hi = static_cast<float>(params.max_depth);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* d = depth_m.ptr<float>(r);
    uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) m[c] = (d[c] >= lo && d[c] <= hi) ? 255 : 0;
  }
  if (params.erode_radius > 0) {
    const int k = 2 * params.erode_radius + 1;
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  }
  return mask.total() ? cv::countNonZero(mask) / static_cast<double>(mask.total()) : 0.0;
}

}  // namespace kinect_vo
