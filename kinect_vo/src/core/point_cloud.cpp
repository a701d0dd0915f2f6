#include "kinect_vo/point_cloud.h"

#include <limits>
#include <vector>

namespace kinect_vo {

int buildOrganisedCloud(const cv::Mat& depth_m, const CameraModel& camera, cv::Mat& cloud) {
  CV_Assert(depth_m.type() == CV_32FC1);
  cloud.create(depth_m.size(), CV_32FC3);
  // Per-column and per-row rays, so the inner loop is two multiplications per pixel.
  std::vector<float> ray_x(depth_m.cols), ray_y(depth_m.rows);
  for (int c = 0; c < depth_m.cols; ++c) ray_x[c] = static_cast<float>((c - camera.cx) / camera.fx);
  for (int r = 0; r < depth_m.rows; ++r) ray_y[r] = static_cast<float>((r - camera.cy) / camera.fy);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int valid = 0;
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* d = depth_m.ptr<float>(r);
    cv::Vec3f* p = cloud.ptr<cv::Vec3f>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const float z = d[c];
      if (z > 0.0f) {
        p[c] = cv::Vec3f(ray_x[c] * z, ray_y[r] * z, z);
        ++valid;
      } else {
        p[c] = cv::Vec3f(nan, nan, nan);
      }
    }
  }
  return valid;
}

}  // namespace kinect_vo
