#pragma once
// Descriptor matching with the thesis's descriptor-distance filter.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "kinect_vo/features.h"

namespace kinect_vo {

struct MatchParams {
  /// Matches with a Hamming distance above this are dropped [bits]. Thesis: ORB 35, AKAZE 70, BRISK 80
  /// (about 110-150 % of the mean match distance). Negative: use the detector's default.
  int max_distance = -1;
  /// Guided matching: project the local model with a constant-velocity guess of the pose and compare each
  /// feature only with landmarks that land near it. Falls back to brute force when it finds too few.
  bool guided = false;
  double guided_radius = 30.0;  ///< search radius around a feature at pyramid level 0 [px]
  int guided_min_matches = 60;  ///< fewer guided matches: redo by brute force [-]
};

/// The thesis's best distance threshold for a detector [bits].
int defaultMaxDistance(DetectorType type);

struct DescriptorMatch {
  int query = -1;    ///< index in the current frame's features
  int train = -1;    ///< index in the model
  int distance = 0;  ///< Hamming distance [bits]
};

/// For every query descriptor, its nearest train descriptor by Hamming distance (brute force), kept only
/// when the distance is <= max_distance [bits]. Both are CV_8U with one descriptor per row and the same width.
/// Output order follows the query rows. `out` is cleared first.
void matchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance, std::vector<DescriptorMatch>& out);

/// Guided matching: `projected` holds each train descriptor's predicted pixel [px] (NaN: behind the camera
/// or unknown) and `query_pixels` each query's pixel [px]. A query is compared only with train descriptors
/// within `radius` [px]; its best is kept when <= max_distance [bits]. When two queries take the same train
/// descriptor, the closer in Hamming distance keeps it. `out` is cleared first.
void matchDescriptorsGuided(const cv::Mat& query, const std::vector<Eigen::Vector2f>& query_pixels,
                            const cv::Mat& train, const std::vector<Eigen::Vector2f>& projected, double radius,
                            int max_distance, std::vector<DescriptorMatch>& out);

}  // namespace kinect_vo
