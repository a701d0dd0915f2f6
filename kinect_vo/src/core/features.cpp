#include "kinect_vo/features.h"

#include <cmath>

namespace kinect_vo {

bool parseDetectorType(const std::string& name, DetectorType& type) {
  if (name == "orb") type = DetectorType::kOrb;
  else if (name == "akaze") type = DetectorType::kAkaze;
  else if (name == "brisk") type = DetectorType::kBrisk;
  else return false;
  return true;
}

std::string toString(DetectorType type) {
  switch (type) {
    case DetectorType::kOrb: return "orb";
    case DetectorType::kAkaze: return "akaze";
    case DetectorType::kBrisk: return "brisk";
  }
  return "unknown";
}

FeatureExtractor::FeatureExtractor(const FeatureParams& params) : params_(params) {
  switch (params.detector) {
    case DetectorType::kOrb:
      detector_ = cv::ORB::create(params.max_features, static_cast<float>(params.orb_scale), params.orb_levels,
                                  31, 0, 2, cv::ORB::HARRIS_SCORE, 31, params.orb_fast_threshold);
      break;
    case DetectorType::kAkaze: detector_ = cv::AKAZE::create(); break;
    case DetectorType::kBrisk: detector_ = cv::BRISK::create(); break;
  }
}

void FeatureExtractor::extract(const cv::Mat& gray, const cv::Mat& mask, const cv::Mat& depth_m,
                               const CameraModel& camera, FeatureSet& out) {
  keypoints_.clear();
  if (params_.detector == DetectorType::kOrb) {
    detector_->detectAndCompute(gray, mask, keypoints_, descriptors_);
  } else {
    // AKAZE and BRISK have no feature cap of their own: keep the strongest before describing.
    detector_->detect(gray, keypoints_, mask);
    cv::KeyPointsFilter::retainBest(keypoints_, params_.max_features);
    detector_->compute(gray, keypoints_, descriptors_);
  }
  out.keypoints.clear();
  out.points.clear();
  out.detected = static_cast<int>(keypoints_.size());
  out.descriptors.create(static_cast<int>(keypoints_.size()), descriptors_.cols > 0 ? descriptors_.cols : 32, CV_8U);
  int kept = 0;
  for (std::size_t i = 0; i < keypoints_.size(); ++i) {
    const cv::KeyPoint& kp = keypoints_[i];
    const int u = static_cast<int>(std::lround(kp.pt.x)), v = static_cast<int>(std::lround(kp.pt.y));
    if (u < 0 || v < 0 || u >= depth_m.cols || v >= depth_m.rows) continue;
    const float z = depth_m.at<float>(v, u);
    if (!(z > 0.0f)) continue;
    Eigen::Vector3f point;
    if (params_.undistort_keypoints && camera.hasDistortion()) {
      const Eigen::Vector2d ideal = camera.undistortPixel(kp.pt.x, kp.pt.y);
      point = camera.backProject(static_cast<float>(ideal.x()), static_cast<float>(ideal.y()), z);
    } else {
      point = camera.backProject(kp.pt.x, kp.pt.y, z);
    }
    out.keypoints.push_back(kp);
    out.points.push_back(point);
    descriptors_.row(static_cast<int>(i)).copyTo(out.descriptors.row(kept));
    ++kept;
  }
  out.descriptors = out.descriptors.rowRange(0, kept);
}

}  // namespace kinect_vo
