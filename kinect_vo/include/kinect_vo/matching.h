#pragma once
// Descriptor matching with the thesis's descriptor-distance filter.

#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/features.h"

namespace kinect_vo {

struct MatchParams {
  /// Matches with a Hamming distance above this are dropped [bits]. Thesis: ORB 35, AKAZE 70, BRISK 80
  /// (about 110-150 % of the mean match distance). Negative: use the detector's default.
  int max_distance = -1;
};

/// The thesis's best distance threshold for a detector [bits].
int defaultMaxDistance(DetectorType type);

struct DescriptorMatch {
  int query = -1;     ///< index in the current frame's features
  int train = -1;     ///< index in the model
  int distance = 0;   ///< Hamming distance [bits]
};

/// For every query descriptor, its nearest train descriptor by Hamming distance (brute force), kept only
/// when the distance is <= max_distance [bits]. Both are CV_8U with one descriptor per row and the same width.
/// Output order follows the query rows. `out` is cleared first.
void matchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance,
                      std::vector<DescriptorMatch>& out);

}  // namespace kinect_vo
