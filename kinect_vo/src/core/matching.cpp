#include "kinect_vo/matching.h"

#include <cmath>
#include <limits>
#include <unordered_map>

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

static int hammingDistance(const cv::Mat& a, int row_a, const cv::Mat& b, int row_b) {
  return cv::hal::normHamming(a.ptr<uchar>(row_a), b.ptr<uchar>(row_b), a.cols);
}

void matchDescriptorsGuided(const cv::Mat& query, const std::vector<Eigen::Vector2f>& query_pixels,
                            const cv::Mat& train, const std::vector<Eigen::Vector2f>& projected, double radius,
                            int max_distance, std::vector<DescriptorMatch>& out) {
  out.clear();
  if (query.empty() || train.empty()) return;
  CV_Assert(query.type() == CV_8U && train.type() == CV_8U && query.cols == train.cols);
  CV_Assert(static_cast<int>(query_pixels.size()) == query.rows && static_cast<int>(projected.size()) == train.rows);
  // Bucket the projected landmarks in square cells of one radius, so a query looks at 3x3 cells.
  const float cell = static_cast<float>(std::max(1.0, radius));
  std::unordered_map<unsigned long long, std::vector<int>> grid;
  grid.reserve(train.rows);
  // Cells left of or above the image are negative: shifting a negative value is undefined (found by the
  // feature_frame fuzzer), so the two 32-bit halves are packed as unsigned.
  auto key = [](int cx, int cy) {
    return (static_cast<unsigned long long>(static_cast<unsigned int>(cx)) << 32) | static_cast<unsigned int>(cy);
  };
  // A pixel from a point at (or behind) the camera is infinite or huge; casting its cell to int would be
  // undefined, so such pixels take no cell (no image is a billion cells wide).
  const float max_cell = 1e9f;
  auto cellOf = [&](const Eigen::Vector2f& p, int& cx, int& cy) {
    if (!p.allFinite()) return false;
    const float fx = std::floor(p.x() / cell), fy = std::floor(p.y() / cell);
    if (!(std::fabs(fx) < max_cell && std::fabs(fy) < max_cell)) return false;
    cx = static_cast<int>(fx);
    cy = static_cast<int>(fy);
    return true;
  };
  for (int t = 0; t < train.rows; ++t) {
    int cx = 0, cy = 0;
    if (!cellOf(projected[t], cx, cy)) continue;
    grid[key(cx, cy)].push_back(t);
  }
  const float r2 = static_cast<float>(radius * radius);
  std::vector<DescriptorMatch> best;
  best.reserve(query.rows);
  for (int q = 0; q < query.rows; ++q) {
    const Eigen::Vector2f& u = query_pixels[q];
    int cx = 0, cy = 0;
    if (!cellOf(u, cx, cy)) continue;
    int best_distance = max_distance + 1, best_train = -1;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it = grid.find(key(cx + dx, cy + dy));
        if (it == grid.end()) continue;
        for (int t : it->second) {
          if ((projected[t] - u).squaredNorm() > r2) continue;
          const int d = hammingDistance(query, q, train, t);
          if (d < best_distance) {
            best_distance = d;
            best_train = t;
          }
        }
      }
    if (best_train >= 0) best.push_back({q, best_train, best_distance});
  }
  // One query per landmark: the closest descriptor wins.
  std::unordered_map<int, int> owner;  // train -> index in best
  owner.reserve(best.size());
  std::vector<bool> keep(best.size(), true);
  for (std::size_t i = 0; i < best.size(); ++i) {
    auto [it, inserted] = owner.emplace(best[i].train, static_cast<int>(i));
    if (inserted) continue;
    if (best[i].distance < best[it->second].distance) {
      keep[it->second] = false;
      it->second = static_cast<int>(i);
    } else {
      keep[i] = false;
    }
  }
  for (std::size_t i = 0; i < best.size(); ++i)
    if (keep[i]) out.push_back(best[i]);
}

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
