#include "kinect_vo/matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>

#include <opencv2/core/hal/hal.hpp>

namespace kinect_vo {

int defaultMaxDistance(DetectorType type) {
  switch (type) {
    case DetectorType::kOrb:
      return 35;
    case DetectorType::kAkaze:
      return 70;
    case DetectorType::kBrisk:
      return 80;
  }
  return 35;
}

namespace {

// 256-bit ORB descriptors as four 64-bit words: XOR and hardware popcount beat a generic kernel call per pair,
// which dominates when 500 descriptors meet a model of thousands.
__attribute__((target("popcnt"))) int hamming256Popcnt(const uint64_t* a, const uint64_t* b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) + __builtin_popcountll(a[2] ^ b[2]) +
         __builtin_popcountll(a[3] ^ b[3]);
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

// Rows of a continuous CV_8U matrix of 32 columns are 8-byte aligned whenever the data pointer is.
bool fastLayout(const cv::Mat& query, const cv::Mat& train) {
  return query.cols == 32 && __builtin_cpu_supports("popcnt") && query.isContinuous() && train.isContinuous() &&
         reinterpret_cast<uintptr_t>(query.data) % 8 == 0 && reinterpret_cast<uintptr_t>(train.data) % 8 == 0;
}

// A cell of the guided search: square, one search radius wide, indexed by floor(pixel / cell).
struct CellIndex {
  float cell = 1.0f;
  // A pixel from a point at (or behind) the camera is infinite or huge; casting its cell to int would be
  // undefined, so such pixels take no cell (no image is a billion cells wide).
  bool of(const Eigen::Vector2f& p, int& cx, int& cy) const {
    if (!p.allFinite()) return false;
    const float fx = std::floor(p.x() / cell), fy = std::floor(p.y() / cell);
    const float max_cell = 1e9f;
    if (!(std::fabs(fx) < max_cell && std::fabs(fy) < max_cell)) return false;
    cx = static_cast<int>(fx);
    cy = static_cast<int>(fy);
    return true;
  }
};

// The guided search visits, for each query, the 3x3 cells around its own: columns -1..1 outer, rows -1..1
// inner, ascending train index within a cell; the first of equal distances wins. Both indexes below keep that
// order, so they give the same matches.

// Hashed cells: any spread of pixels (the general case, and the fallback when the queries span too many cells
// for a flat array). Cells left of or above the image are negative: shifting a negative value is undefined
// (found by the feature_frame fuzzer), so the two 32-bit halves are packed as unsigned.
class HashedCells {
 public:
  HashedCells(const CellIndex& index, const std::vector<Eigen::Vector2f>& projected) : projected_(&projected) {
    cells_.reserve(projected.size());
    for (int t = 0; t < static_cast<int>(projected.size()); ++t) {
      int cx = 0, cy = 0;
      if (index.of(projected[t], cx, cy)) cells_[key(cx, cy)].push_back(t);
    }
  }
  template <typename Visit>
  void forEach(int cx, int cy, Visit&& visit) const {
    const auto it = cells_.find(key(cx, cy));
    if (it == cells_.end()) return;
    for (int t : it->second) visit(t, (*projected_)[static_cast<std::size_t>(t)], -1);
  }

 private:
  static unsigned long long key(int cx, int cy) {
    return (static_cast<unsigned long long>(static_cast<unsigned int>(cx)) << 32) | static_cast<unsigned int>(cy);
  }
  const std::vector<Eigen::Vector2f>* projected_;
  std::unordered_map<unsigned long long, std::vector<int>> cells_;
};

// Flat cells over the queries' cell range plus one cell of margin (nothing outside it can be within a radius
// of a query): one counting pass and one fill, no allocation per cell. Landmarks are filled in ascending
// index, so each cell lists them in the order the hashed cells do. Their pixels (and, for 256-bit descriptors,
// the descriptors) are copied in cell order, so a query reads its neighbours from consecutive memory instead
// of from all over a model of thousands.
class FlatCells {
 public:
  // Cells spanned by the queries above which the hashed index is used instead [-] (a frame of 640x480 with
  // a 30 px radius spans 22 x 16 cells).
  static constexpr long kMaxCells = 1 << 20;

  FlatCells(const CellIndex& index, const std::vector<Eigen::Vector2f>& projected, int x0, int y0, int width,
            int height, const uint64_t* train_words = nullptr)
      : x0_(x0), y0_(y0), width_(width), height_(height), start_(static_cast<std::size_t>(width) * height + 1, 0) {
    std::vector<int> cell_of(projected.size(), -1);
    for (std::size_t t = 0; t < projected.size(); ++t) {
      int cx = 0, cy = 0;
      if (!index.of(projected[t], cx, cy)) continue;
      const long x = static_cast<long>(cx) - x0_, y = static_cast<long>(cy) - y0_;
      if (x < 0 || y < 0 || x >= width_ || y >= height_) continue;
      cell_of[t] = static_cast<int>(y * width_ + x);
      ++start_[static_cast<std::size_t>(cell_of[t]) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    const std::size_t members = static_cast<std::size_t>(start_.back());
    members_.resize(members);
    pixels_.resize(members);
    if (train_words) words_.resize(4 * members);
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t t = 0; t < projected.size(); ++t) {
      if (cell_of[t] < 0) continue;
      const std::size_t k = static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[t])]++);
      members_[k] = static_cast<int>(t);
      pixels_[k] = projected[t];
      if (train_words) std::copy(train_words + 4 * t, train_words + 4 * t + 4, words_.begin() + 4 * k);
    }
  }
  template <typename Visit>
  void forEach(int cx, int cy, Visit&& visit) const {
    const long x = static_cast<long>(cx) - x0_, y = static_cast<long>(cy) - y0_;
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
    const std::size_t c = static_cast<std::size_t>(y * width_ + x);
    for (int k = start_[c]; k < start_[c + 1]; ++k)
      visit(members_[static_cast<std::size_t>(k)], pixels_[static_cast<std::size_t>(k)], k);
  }
  /// The k-th member's descriptor words (when built with train_words).
  const uint64_t* words(int k) const { return words_.data() + 4 * static_cast<std::size_t>(k); }

 private:
  long x0_, y0_, width_, height_;
  std::vector<int> start_;    // cell c holds members k in [start_[c], start_[c + 1])
  std::vector<int> members_;  // train index of member k
  std::vector<Eigen::Vector2f> pixels_;
  std::vector<uint64_t> words_;
};

template <typename Cells, typename Distance>
void bestGuided(const Cells& cells, const CellIndex& index, const std::vector<Eigen::Vector2f>& query_pixels, float r2,
                int max_distance, Distance&& distance, std::vector<DescriptorMatch>& best) {
  for (int q = 0; q < static_cast<int>(query_pixels.size()); ++q) {
    const Eigen::Vector2f& u = query_pixels[q];
    int cx = 0, cy = 0;
    if (!index.of(u, cx, cy)) continue;
    int best_distance = max_distance + 1, best_train = -1;
    auto visit = [&](int t, const Eigen::Vector2f& p, int k) {
      if ((p - u).squaredNorm() > r2) return;
      const int d = distance(cells, q, t, k);
      if (d < best_distance) {
        best_distance = d;
        best_train = t;
      }
    };
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) cells.forEach(cx + dx, cy + dy, visit);
    if (best_train >= 0) best.push_back({q, best_train, best_distance});
  }
}

template <typename Distance>
void bestGuidedAnyIndex(const CellIndex& index, const std::vector<Eigen::Vector2f>& query_pixels,
                        const std::vector<Eigen::Vector2f>& projected, float r2, int max_distance, Distance&& distance,
                        std::vector<DescriptorMatch>& best, const uint64_t* train_words = nullptr) {
  // The queries' cell range decides between the flat and the hashed index.
  bool any = false;
  int x_min = 0, x_max = 0, y_min = 0, y_max = 0;
  for (const Eigen::Vector2f& u : query_pixels) {
    int cx = 0, cy = 0;
    if (!index.of(u, cx, cy)) continue;
    if (!any) {
      x_min = x_max = cx;
      y_min = y_max = cy;
      any = true;
    }
    x_min = std::min(x_min, cx);
    x_max = std::max(x_max, cx);
    y_min = std::min(y_min, cy);
    y_max = std::max(y_max, cy);
  }
  if (!any) return;
  const long width = static_cast<long>(x_max) - x_min + 3, height = static_cast<long>(y_max) - y_min + 3;
  if (width * height <= FlatCells::kMaxCells) {
    const FlatCells cells(index, projected, x_min - 1, y_min - 1, static_cast<int>(width), static_cast<int>(height),
                          train_words);
    bestGuided(cells, index, query_pixels, r2, max_distance, distance, best);
  } else {
    const HashedCells cells(index, projected);
    bestGuided(cells, index, query_pixels, r2, max_distance, distance, best);
  }
}

__attribute__((target("popcnt"))) void bestGuidedPopcnt(const cv::Mat& query, const cv::Mat& train,
                                                        const CellIndex& index,
                                                        const std::vector<Eigen::Vector2f>& query_pixels,
                                                        const std::vector<Eigen::Vector2f>& projected, float r2,
                                                        int max_distance, std::vector<DescriptorMatch>& best) {
  const uint64_t* q_words = query.ptr<uint64_t>(0);
  const uint64_t* t_words = train.ptr<uint64_t>(0);
  struct Distance {
    const uint64_t *q_words, *t_words;
    int operator()(const FlatCells& cells, int q, int, int k) const {
      return hamming256Popcnt(q_words + 4 * q, cells.words(k));
    }
    int operator()(const HashedCells&, int q, int t, int) const {
      return hamming256Popcnt(q_words + 4 * q, t_words + 4 * t);
    }
  };
  bestGuidedAnyIndex(index, query_pixels, projected, r2, max_distance, Distance{q_words, t_words}, best, t_words);
}

}  // namespace

void matchDescriptorsGuided(const cv::Mat& query, const std::vector<Eigen::Vector2f>& query_pixels,
                            const cv::Mat& train, const std::vector<Eigen::Vector2f>& projected, double radius,
                            int max_distance, std::vector<DescriptorMatch>& out) {
  out.clear();
  if (query.empty() || train.empty()) return;
  CV_Assert(query.type() == CV_8U && train.type() == CV_8U && query.cols == train.cols);
  CV_Assert(static_cast<int>(query_pixels.size()) == query.rows && static_cast<int>(projected.size()) == train.rows);
  // Square cells of one radius, so a query looks at 3x3 cells.
  CellIndex index;
  index.cell = static_cast<float>(std::max(1.0, radius));
  const float r2 = static_cast<float>(radius * radius);
  std::vector<DescriptorMatch> best;
  best.reserve(query.rows);
  if (fastLayout(query, train)) {
    bestGuidedPopcnt(query, train, index, query_pixels, projected, r2, max_distance, best);
  } else {
    bestGuidedAnyIndex(
        index, query_pixels, projected, r2, max_distance,
        [&](const auto&, int q, int t, int) {
          return cv::hal::normHamming(query.ptr<uchar>(q), train.ptr<uchar>(t), query.cols);
        },
        best);
  }
  // One query per landmark: the closest descriptor wins (the earlier query on a tie).
  std::vector<int> owner(static_cast<std::size_t>(train.rows), -1);  // train -> index in best
  std::vector<bool> keep(best.size(), true);
  for (std::size_t i = 0; i < best.size(); ++i) {
    int& o = owner[static_cast<std::size_t>(best[i].train)];
    if (o < 0) {
      o = static_cast<int>(i);
    } else if (best[i].distance < best[static_cast<std::size_t>(o)].distance) {
      keep[static_cast<std::size_t>(o)] = false;
      o = static_cast<int>(i);
    } else {
      keep[i] = false;
    }
  }
  for (std::size_t i = 0; i < best.size(); ++i)
    if (keep[i]) out.push_back(best[i]);
}

void matchDescriptors(const cv::Mat& query, const cv::Mat& train, int max_distance, std::vector<DescriptorMatch>& out) {
  out.clear();
  if (query.empty() || train.empty()) return;
  CV_Assert(query.type() == CV_8U && train.type() == CV_8U && query.cols == train.cols);
  out.reserve(query.rows);
  const bool fast = fastLayout(query, train);
  std::vector<DescriptorMatch> best(query.rows);
  // Brute force split over query rows, so both cores share it.
  cv::parallel_for_(cv::Range(0, query.rows), [&](const cv::Range& range) {
    if (fast)
      nearest256Popcnt(query, train, range, best);
    else
      nearestGeneric(query, train, range, best);
  });
  for (const DescriptorMatch& m : best)
    if (m.train >= 0 && m.distance <= max_distance) out.push_back(m);
}

}  // namespace kinect_vo
