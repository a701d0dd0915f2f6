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

namespace {

// 256-bit ORB descriptors as four 64-bit words: XOR and hardware popcount beat a generic kernel call per pair,
// which dominates when 500 descriptors meet a model of thousands.
__attribute__((target("popcnt"))) int hamming256Popcnt(const uint64_t* a, const uint64_t* b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}

__attribute__((target("popcnt"))) void nearest256Popcnt(const cv::Mat& query, const cv::Mat& train,
                                                         const cv::Range& rows, std::vector<DescriptorMatch>& best) {
  for (int q = rows.start; q < rows.end; ++q) {
    const uint64_t* qd = query.ptr<uint64_t>(q);
    int best_distance = std::numeric_limits<int>::max(), best_train = -1;
    for (int t = 0; t < train.rows; ++t) {
      const int d = hamming256Popcnt(qd, train.ptr<uint64_t>(t));
      if (d < best_distance) {
        best_distance = d;
        best_train = t;
      }
    }
    best[q] = {q, best_train, best_distance};
  }
}

void nearestGeneric(const cv::Mat& query, const cv::Mat& train, const cv::Range& rows,
                    std::vector<DescriptorMatch>& best) {
  for (int q = rows.start; q < rows.end; ++q) {
    const uchar* qd = query.ptr<uchar>(q);
    int best_distance = std::numeric_limits<int>::max(), best_train = -1;
    for (int t = 0; t < train.rows; ++t) {
      const int d = cv::hal::normHamming(qd, train.ptr<uchar>(t), query.cols);
      if (d < best_distance) {
        best_distance = d;
        best_train = t;
      }
    }
    best[q] = {q, best_train, best_distance};
  }
}

}  // namespace

void matchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance,
                      std::vector<DescriptorMatch>& out) {
  out.clear();
  if (query.empty() || train.empty()) return;
  CV_Assert(query.type() == CV_8U && train.type() == CV_8U && query.cols == train.cols);
  out.reserve(query.rows);
  // Rows of a continuous CV_8U matrix of 32 columns are 8-byte aligned whenever the data pointer is.
  const bool fast = query.cols == 32 && __builtin_cpu_supports("popcnt") && query.isContinuous() &&
                    train.isContinuous() && reinterpret_cast<uintptr_t>(query.data) % 8 == 0 &&
                    reinterpret_cast<uintptr_t>(train.data) % 8 == 0;
  std::vector<DescriptorMatch> best(query.rows);
  // Brute force split over query rows, so both cores share it.
  cv::parallel_for_(cv::Range(0, query.rows), [&](const cv::Range& range) {
    if (fast) nearest256Popcnt(query, train, range, best);
    else nearestGeneric(query, train, range, best);
  });
  for (const DescriptorMatch& m : best)
    if (m.train >= 0 && m.distance <= max_distance) out.push_back(m);
}

}  // namespace kinect_vo
