#include "kinect_vo/matching.h"

#include <limits>

#include <opencv2/core/hal/hal.hpp>

namespace kinect_vo {

int defaultMaxDistance(DetectorType type) {
  switch (type) {
    case DetectorType::kOrb: return 35;
    case DetectorType::kAkaze: return 70;
    case DetectorType::kBrisk: return 80;
  }
  return 35;
}

void matchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance,
                      std::vector<DescriptorMatch>& out) {
  out.clear();
  if (query.empty() || train.empty()) return;
  CV_Assert(query.type() == CV_8U && train.type() == CV_8U && query.cols == train.cols);
  const int bytes = query.cols;
  out.reserve(query.rows);
  // Brute force with OpenCV's vectorised Hamming kernel; split over rows so both cores share it.
  std::vector<DescriptorMatch> best(query.rows);
  cv::parallel_for_(cv::Range(0, query.rows), [&](const cv::Range& range) {
    for (int q = range.start; q < range.end; ++q) {
      const uchar* qd = query.ptr<uchar>(q);
      int best_distance = std::numeric_limits<int>::max(), best_train = -1;
      for (int t = 0; t < train.rows; ++t) {
        const int d = cv::hal::normHamming(qd, train.ptr<uchar>(t), bytes);
        if (d < best_distance) {
          best_distance = d;
          best_train = t;
        }
      }
      best[q] = {q, best_train, best_distance};
    }
  });
  for (const DescriptorMatch& m : best)
    if (m.train >= 0 && m.distance <= max_distance) out.push_back(m);
}

}  // namespace kinect_vo
