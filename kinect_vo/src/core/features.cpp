#include "kinect_vo/features.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace kinect_vo {

bool parseDetectorType(const std::string& name, DetectorType& type) {
  if (name == "orb")
    type = DetectorType::kOrb;
  else if (name == "akaze")
    type = DetectorType::kAkaze;
  else if (name == "brisk")
    type = DetectorType::kBrisk;
  else
    return false;
  return true;
}

std::string toString(DetectorType type) {
  switch (type) {
    case DetectorType::kOrb:
      return "orb";
    case DetectorType::kAkaze:
      return "akaze";
    case DetectorType::kBrisk:
      return "brisk";
  }
  return "unknown";
}

namespace {

// The indices of at most `count` keypoints, taking the best remaining one of every grid cell in turn (the best
// of each cell first, then the second best of each, ...), strongest first within a turn.
std::vector<int> balancedSelection(const std::vector<cv::KeyPoint>& keypoints, int count, int cells_x,
                                   const cv::Size& image) {
  std::vector<int> by_response(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) by_response[i] = static_cast<int>(i);
  std::stable_sort(by_response.begin(), by_response.end(),
                   [&](int a, int b) { return keypoints[a].response > keypoints[b].response; });
  const double cell = static_cast<double>(image.width) / std::max(1, cells_x);
  const int cells_y = std::max(1, static_cast<int>(std::lround(image.height / cell)));
  std::vector<int> taken(static_cast<std::size_t>(std::max(1, cells_x) * cells_y), 0);
  std::vector<std::pair<int, int>> order;  // (turn within its cell, rank by response)
  order.reserve(keypoints.size());
  for (std::size_t rank = 0; rank < by_response.size(); ++rank) {
    const cv::Point2f& pt = keypoints[by_response[rank]].pt;
    const int cx = std::min(cells_x - 1, std::max(0, static_cast<int>(pt.x / cell)));
    const int cy = std::min(cells_y - 1, std::max(0, static_cast<int>(pt.y / cell)));
    order.emplace_back(taken[static_cast<std::size_t>(cy * cells_x + cx)]++, static_cast<int>(rank));
  }
  std::sort(order.begin(), order.end());
  std::vector<int> selected;
  const std::size_t kept = std::min(order.size(), static_cast<std::size_t>(std::max(0, count)));
  selected.reserve(kept);
  for (std::size_t k = 0; k < kept; ++k) selected.push_back(by_response[order[k].second]);
  return selected;
}

}  // namespace

FeatureExtractor::FeatureExtractor(const FeatureParams& params) : params_(params) {
  const int orb_candidates =
      params.balance_cells > 0
          ? static_cast<int>(std::ceil(params.max_features * std::max(1.0, params.balance_oversample)))
          : params.max_features;
  switch (params.detector) {
    case DetectorType::kOrb:
      detector_ = cv::ORB::create(orb_candidates, static_cast<float>(params.orb_scale), params.orb_levels, 31, 0, 2,
                                  cv::ORB::HARRIS_SCORE, 31, params.orb_fast_threshold);
      break;
    case DetectorType::kAkaze:
      detector_ = cv::AKAZE::create();
      break;
    case DetectorType::kBrisk:
      detector_ = cv::BRISK::create();
      break;
  }
}

void FeatureExtractor::extract(const cv::Mat& gray, const cv::Mat& mask, const cv::Mat& depth_m,
                               const CameraModel& camera, FeatureSet& out) {
  keypoints_.clear();
  const bool balanced = params_.balance_cells > 0;
  if (params_.detector == DetectorType::kOrb) {
    detector_->detectAndCompute(gray, mask, keypoints_, descriptors_);
    if (balanced && static_cast<int>(keypoints_.size()) > params_.max_features) {
      // ORB described all its candidates (one pyramid for both); keep the selected rows.
      const std::vector<int> selected =
          balancedSelection(keypoints_, params_.max_features, params_.balance_cells, gray.size());
      std::vector<cv::KeyPoint> kept_keypoints;
      cv::Mat kept_descriptors(static_cast<int>(selected.size()), descriptors_.cols, descriptors_.type());
      for (std::size_t k = 0; k < selected.size(); ++k) {
        kept_keypoints.push_back(keypoints_[static_cast<std::size_t>(selected[k])]);
        descriptors_.row(selected[k]).copyTo(kept_descriptors.row(static_cast<int>(k)));
      }
      keypoints_.swap(kept_keypoints);
      descriptors_ = kept_descriptors;
    }
  } else {
    // AKAZE and BRISK have no feature cap of their own: select before describing.
    detector_->detect(gray, keypoints_, mask);
    if (balanced) {
      std::vector<cv::KeyPoint> kept_keypoints;
      for (int i : balancedSelection(keypoints_, params_.max_features, params_.balance_cells, gray.size()))
        kept_keypoints.push_back(keypoints_[static_cast<std::size_t>(i)]);
      keypoints_.swap(kept_keypoints);
    } else {
      cv::KeyPointsFilter::retainBest(keypoints_, params_.max_features);
    }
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
