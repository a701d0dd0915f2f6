#pragma once
// Keypoint detection inside the depth mask, description, and back-projection to 3D.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "kinect_vo/camera_model.h"

namespace kinect_vo {

enum class DetectorType { kOrb, kAkaze, kBrisk };

/// Parses "orb", "akaze" or "brisk"; returns false for anything else.
bool parseDetectorType(const std::string& name, DetectorType& type);
std::string toString(DetectorType type);

struct FeatureParams {
  DetectorType detector = DetectorType::kOrb;
  int max_features = 500;       ///< feature cap per frame [-] (strongest responses kept)
  int orb_levels = 8;           ///< ORB pyramid levels [-]
  double orb_scale = 1.2;       ///< ORB pyramid scale factor [-]
  int orb_fast_threshold = 20;  ///< ORB FAST threshold [grey levels]
  /// Spread the keypoints over the image: detect `balance_oversample` x `max_features` candidates, then keep
  /// the best of every cell of a grid `balance_cells` wide (rows in proportion) in turn, so a small strongly
  /// textured region (a poster, a passing object) cannot take every feature. 0 = off: the strongest overall.
  int balance_cells = 0;            ///< grid cells across the image width [-]
  double balance_oversample = 2.0;  ///< candidates detected per kept feature [-] (>= 1)
  /// Undistort keypoint pixels before back-projection (matters for TUM fr1, k1 = 0.26); the thesis does not,
  /// the `default` configuration does.
  bool undistort_keypoints = false;
};

/// The features of one frame that have a depth measurement. Index i refers to the same feature in
/// every member.
struct FeatureSet {
  std::vector<cv::KeyPoint> keypoints;  ///< image position [px] (as detected, distorted)
  cv::Mat descriptors;                  ///< one row per feature, CV_8U (binary descriptors)
  std::vector<Eigen::Vector3f> points;  ///< position in the camera optical frame [m]
  int detected = 0;                     ///< keypoints found before dropping those without depth [-]

  std::size_t size() const { return keypoints.size(); }
};

/// Detects and describes features on the detection image within the mask and places them in 3D.
class FeatureExtractor {
 public:
  explicit FeatureExtractor(const FeatureParams& params = FeatureParams());

  /// `gray` CV_8UC1 detection image, `mask` CV_8UC1 (255 = usable), `depth_m` CV_32FC1 [m].
  /// Keypoints whose depth pixel is invalid are dropped. Fills `out` (its buffers are reused).
  void extract(const cv::Mat& gray, const cv::Mat& mask, const cv::Mat& depth_m, const CameraModel& camera,
               FeatureSet& out);

  const FeatureParams& params() const { return params_; }

 private:
  FeatureParams params_;
  cv::Ptr<cv::Feature2D> detector_;
  std::vector<cv::KeyPoint> keypoints_;
  cv::Mat descriptors_;
};

}  // namespace kinect_vo
