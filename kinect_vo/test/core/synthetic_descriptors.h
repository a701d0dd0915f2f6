#pragma once
// Binary descriptors with a known two-level cluster structure, for the vocabulary and loop index tests:
// 10 random top prototypes, 10 sub-prototypes each (48 bits flipped from their top prototype), and descriptors
// with at most 6 bits flipped from a sub-prototype. Sub-clusters are then far apart (~80 bits within a top
// cluster, ~128 across) compared with their own spread (<= 12 bits), so a k = 10, L = 2 vocabulary has one word per
// sub-cluster.

#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>

#include "kinect_vo/binary_vocabulary.h"

namespace kinect_vo {
namespace test {

class ClusteredDescriptors {
 public:
  static constexpr int kTop = 10, kSub = 10, kClusters = kTop * kSub;

  explicit ClusteredDescriptors(std::uint32_t seed = 3) : rng_(seed) {
    for (int t = 0; t < kTop; ++t) {
      std::vector<std::uint8_t> top(kVocabularyDescriptorBytes);
      for (auto& b : top) b = static_cast<std::uint8_t>(rng_());
      for (int s = 0; s < kSub; ++s) prototypes_.push_back(flipped(top, 48));
    }
  }

  /// `count` descriptors of sub-cluster `cluster` (0..99), one per row.
  cv::Mat sample(int cluster, int count) {
    cv::Mat out(count, kVocabularyDescriptorBytes, CV_8UC1);
    for (int r = 0; r < count; ++r) {
      const std::vector<std::uint8_t> d = flipped(prototypes_[cluster], std::uniform_int_distribution<int>(0, 6)(rng_));
      std::copy(d.begin(), d.end(), out.ptr<std::uint8_t>(r));
    }
    return out;
  }

  /// One image's descriptors: `per_cluster` of each of `clusters`.
  cv::Mat image(const std::vector<int>& clusters, int per_cluster) {
    cv::Mat out;
    for (int c : clusters) out.push_back(sample(c, per_cluster));
    return out;
  }

  const std::vector<std::uint8_t>& prototype(int cluster) const { return prototypes_[cluster]; }
  std::mt19937& rng() { return rng_; }

 private:
  // `bits` distinct bits of `d` flipped.
  std::vector<std::uint8_t> flipped(const std::vector<std::uint8_t>& d, int bits) {
    std::vector<std::uint8_t> out = d;
    std::vector<int> order(256);
    for (int i = 0; i < 256; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng_);
    for (int i = 0; i < bits; ++i) out[order[i] / 8] ^= static_cast<std::uint8_t>(1u << (order[i] % 8));
    return out;
  }

  std::mt19937 rng_;
  std::vector<std::vector<std::uint8_t>> prototypes_;
};

}  // namespace test
}  // namespace kinect_vo
