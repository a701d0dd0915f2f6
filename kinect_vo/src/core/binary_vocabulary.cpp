#include "kinect_vo/binary_vocabulary.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>

#include "octomap_sink/safe_files.h"

namespace kinect_vo {

namespace {

using Bits = std::array<std::uint64_t, 4>;

constexpr char kMagic[8] = {'K', 'V', 'B', 'O', 'W', 'V', 'O', 'C'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 8 + 6 * 4;
constexpr std::size_t kNodeBytes = 4 + 1 + kVocabularyDescriptorBytes + 4;
constexpr std::size_t kTrailerBytes = 8;
// A vocabulary of 10^6 words (k = 10, L = 6) is already far beyond what RGB-D place recognition uses; anything
// larger in a file is corruption, and this bounds what a reader allocates (~2.2 M nodes, ~90 MB in memory).
constexpr std::uint64_t kMaxNodes = 2300000;
constexpr std::size_t kMaxFileBytes = 64u << 20;
constexpr float kMaxWeight = 1000.0f;

Bits bitsOf(const std::uint8_t* descriptor) {
  Bits b;
  std::memcpy(b.data(), descriptor, kVocabularyDescriptorBytes);
  return b;
}

int hamming(const Bits& a, const Bits& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) + __builtin_popcountll(a[2] ^ b[2]) +
         __builtin_popcountll(a[3] ^ b[3]);
}

int hamming(const std::uint64_t* a, const Bits& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) + __builtin_popcountll(a[2] ^ b[2]) +
         __builtin_popcountll(a[3] ^ b[3]);
}

// The bitwise majority of the members (ties give 0): the centre that minimises the summed Hamming distance.
Bits majority(const std::vector<Bits>& all, const std::vector<std::uint32_t>& members) {
  std::array<std::uint32_t, 256> ones{};
  for (std::uint32_t m : members) {
    const Bits& d = all[m];
    for (int w = 0; w < 4; ++w) {
      std::uint64_t word = d[w];
      while (word != 0) {
        ones[w * 64 + __builtin_ctzll(word)]++;
        word &= word - 1;
      }
    }
  }
  Bits centre{0, 0, 0, 0};
  for (int bit = 0; bit < 256; ++bit)
    if (2 * ones[bit] > members.size()) centre[bit / 64] |= std::uint64_t{1} << (bit % 64);
  return centre;
}

// k-majority clustering of `members`: greedy k-means++ seeding on squared Hamming distances, then rounds of
// assignment to the nearest centre and majority centres until no assignment changes. Returns the clusters (no
// empty ones; fewer than k when there are fewer distinct descriptors).
std::vector<std::vector<std::uint32_t>> kMajority(const std::vector<Bits>& all,
                                                  const std::vector<std::uint32_t>& members, int k, int max_iterations,
                                                  std::mt19937& rng) {
  std::vector<Bits> centres;
  centres.push_back(all[members[std::uniform_int_distribution<std::size_t>(0, members.size() - 1)(rng)]]);
  std::vector<double> nearest_sq(members.size());
  for (std::size_t i = 0; i < members.size(); ++i) {
    const double d = hamming(all[members[i]], centres[0]);
    nearest_sq[i] = d * d;
  }
  // Greedy k-means++ (as scikit-learn seeds): of a few candidates drawn in proportion to the squared distance,
  // the one that lowers the summed squared distance most. Plain k-means++ often puts two seeds into one cluster
  // when the clusters have clusters inside them, which the vocabulary's levels always have.
  const int tries = 2 + static_cast<int>(std::log(static_cast<double>(k)));
  std::vector<double> candidate_sq(members.size()), best_sq(members.size());
  while (static_cast<int>(centres.size()) < k) {
    double total = 0.0;
    for (double d : nearest_sq) total += d;
    if (total <= 0.0) break;  // every member equals a centre already
    double best_potential = std::numeric_limits<double>::infinity();
    std::size_t best_candidate = members.size();
    for (int t = 0; t < tries; ++t) {
      double pick = std::uniform_real_distribution<double>(0.0, total)(rng);
      std::size_t chosen = members.size();
      for (std::size_t i = 0; i < members.size(); ++i) {
        if (nearest_sq[i] <= 0.0) continue;
        chosen = i;
        pick -= nearest_sq[i];
        if (pick < 0.0) break;
      }
      if (chosen == members.size()) break;
      double potential = 0.0;
      for (std::size_t i = 0; i < members.size(); ++i) {
        const double d = hamming(all[members[i]], all[members[chosen]]);
        candidate_sq[i] = std::min(nearest_sq[i], d * d);
        potential += candidate_sq[i];
      }
      if (potential < best_potential) {
        best_potential = potential;
        best_candidate = chosen;
        best_sq.swap(candidate_sq);
      }
    }
    if (best_candidate == members.size()) break;
    centres.push_back(all[members[best_candidate]]);
    nearest_sq.swap(best_sq);
    best_sq.resize(members.size());
  }

  std::vector<int> assignment(members.size(), -1);
  std::vector<std::vector<std::uint32_t>> clusters(centres.size());
  for (int iteration = 0; iteration < std::max(1, max_iterations); ++iteration) {
    bool changed = false;
    for (auto& c : clusters) c.clear();
    for (std::size_t i = 0; i < members.size(); ++i) {
      int best = 0, best_distance = std::numeric_limits<int>::max();
      for (std::size_t c = 0; c < centres.size(); ++c) {
        const int d = hamming(all[members[i]], centres[c]);
        if (d < best_distance) {
          best_distance = d;
          best = static_cast<int>(c);
        }
      }
      if (assignment[i] != best) changed = true;
      assignment[i] = best;
      clusters[best].push_back(members[i]);
    }
    if (!changed && iteration > 0) break;
    for (std::size_t c = 0; c < centres.size(); ++c)
      if (!clusters[c].empty()) centres[c] = majority(all, clusters[c]);
  }
  clusters.erase(std::remove_if(clusters.begin(), clusters.end(), [](const auto& c) { return c.empty(); }),
                 clusters.end());
  return clusters;
}

// The summed Hamming distance of the members to their cluster's majority centre.
std::uint64_t distortion(const std::vector<Bits>& all, const std::vector<std::vector<std::uint32_t>>& clusters) {
  std::uint64_t total = 0;
  for (const auto& cluster : clusters) {
    const Bits centre = majority(all, cluster);
    for (std::uint32_t m : cluster) total += static_cast<std::uint64_t>(hamming(all[m], centre));
  }
  return total;
}

// k-means++ leaves a cluster of the data uncovered now and then (two seeds in one cluster), and the rounds after
// rarely recover; the best of a few seedings costs training time only.
std::vector<std::vector<std::uint32_t>> bestKMajority(const std::vector<Bits>& all,
                                                      const std::vector<std::uint32_t>& members, int k,
                                                      int max_iterations, int attempts, std::mt19937& rng) {
  std::vector<std::vector<std::uint32_t>> best = kMajority(all, members, k, max_iterations, rng);
  if (members.size() <= static_cast<std::size_t>(k)) return best;  // every descriptor its own cluster already
  std::uint64_t best_distortion = distortion(all, best);
  for (int a = 1; a < attempts && best_distortion > 0; ++a) {
    std::vector<std::vector<std::uint32_t>> clusters = kMajority(all, members, k, max_iterations, rng);
    const std::uint64_t d = distortion(all, clusters);
    if (d < best_distortion) {
      best_distortion = d;
      best = std::move(clusters);
    }
  }
  return best;
}

void putU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void putU64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
std::uint32_t getU32(const std::string& in, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(in[at + i])) << (8 * i);
  return v;
}
std::uint64_t getU64(const std::string& in, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(in[at + i])) << (8 * i);
  return v;
}
std::uint64_t fnv1a(const std::string& bytes, std::size_t length) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < length; ++i) {
    h ^= static_cast<std::uint8_t>(bytes[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// k^1 + ... + k^L, saturated above kMaxNodes.
std::uint64_t maxTreeNodes(std::uint64_t k, std::uint64_t levels) {
  std::uint64_t total = 0, level = 1;
  for (std::uint64_t l = 0; l < levels; ++l) {
    level *= k;
    total += level;
    if (total > kMaxNodes) return kMaxNodes + 1;
  }
  return total;
}

}  // namespace

std::string BinaryVocabulary::train(const std::vector<cv::Mat>& images, const VocabularyParams& params) {
  *this = BinaryVocabulary();
  if (params.branching < 2 || params.branching > 64) return "branching must be within 2..64";
  if (params.depth < 1 || params.depth > 8) return "depth must be within 1..8";
  if (params.attempts < 1 || params.attempts > 100) return "attempts must be within 1..100";
  if (maxTreeNodes(params.branching, params.depth) > kMaxNodes) return "branching^depth is too large a tree";
  std::vector<Bits> all;
  for (const cv::Mat& d : images) {
    if (d.empty()) continue;
    if (d.type() != CV_8UC1 || d.cols != kVocabularyDescriptorBytes)
      return "descriptors must be CV_8UC1 with 32 columns (ORB), got " + std::to_string(d.cols) + " columns";
    for (int r = 0; r < d.rows; ++r) all.push_back(bitsOf(d.ptr<std::uint8_t>(r)));
  }
  if (all.empty()) return "no descriptors to train on";

  std::mt19937 rng(params.seed);
  std::vector<Node> nodes(1);
  struct Pending {
    std::uint32_t node;
    int depth;
    std::vector<std::uint32_t> members;
  };
  std::deque<Pending> queue;
  {
    Pending root{0, 0, std::vector<std::uint32_t>(all.size())};
    for (std::size_t i = 0; i < all.size(); ++i) root.members[i] = static_cast<std::uint32_t>(i);
    queue.push_back(std::move(root));
  }
  // Breadth-first: nodes are processed in index order, so every node's children are contiguous and the parents
  // of the node list never decrease (what the file format requires).
  while (!queue.empty()) {
    Pending p = std::move(queue.front());
    queue.pop_front();
    if (p.depth >= params.depth || p.members.size() <= 1) continue;  // a leaf
    std::vector<std::vector<std::uint32_t>> clusters =
        bestKMajority(all, p.members, params.branching, params.max_iterations, params.attempts, rng);
    if (clusters.size() <= 1 && p.node != 0) continue;  // identical descriptors: nothing left to tell apart
    nodes[p.node].first_child = static_cast<std::uint32_t>(nodes.size());
    nodes[p.node].child_count = static_cast<std::uint32_t>(clusters.size());
    for (auto& cluster : clusters) {
      Node child;
      const Bits centre = majority(all, cluster);
      std::copy(centre.begin(), centre.end(), child.bits);
      child.parent = p.node;
      queue.push_back(Pending{static_cast<std::uint32_t>(nodes.size()), p.depth + 1, std::move(cluster)});
      nodes.push_back(child);
    }
  }
  branching_ = params.branching;
  depth_ = params.depth;
  nodes_ = std::move(nodes);
  for (std::uint32_t n = 1; n < nodes_.size(); ++n) {
    if (nodes_[n].child_count == 0) {
      nodes_[n].word = static_cast<std::uint32_t>(word_nodes_.size());
      word_nodes_.push_back(n);
    }
  }

  // Inverse document frequency over the training images. A word no image reaches by descent (its members went
  // to a neighbour in the last round) gets the weight of a word seen once.
  std::vector<std::uint32_t> images_with_word(word_nodes_.size(), 0);
  std::vector<std::uint32_t> last_image(word_nodes_.size(), std::numeric_limits<std::uint32_t>::max());
  std::uint32_t image_count = 0;
  for (const cv::Mat& d : images) {
    if (d.empty()) continue;
    for (int r = 0; r < d.rows; ++r) {
      const std::uint32_t w = wordOf(d.ptr<std::uint8_t>(r));
      if (last_image[w] != image_count) {
        last_image[w] = image_count;
        images_with_word[w]++;
      }
    }
    ++image_count;
  }
  word_weights_.resize(word_nodes_.size());
  for (std::size_t w = 0; w < word_nodes_.size(); ++w)
    word_weights_[w] = static_cast<float>(
        std::log(static_cast<double>(image_count) / std::max<std::uint32_t>(1, images_with_word[w])));
  return "";
}

std::uint32_t BinaryVocabulary::wordOf(const std::uint8_t* descriptor) const {
  const Bits d = bitsOf(descriptor);
  std::uint32_t n = 0;
  while (nodes_[n].child_count > 0) {
    const Node& parent = nodes_[n];
    std::uint32_t best = parent.first_child;
    int best_distance = std::numeric_limits<int>::max();
    for (std::uint32_t c = parent.first_child; c < parent.first_child + parent.child_count; ++c) {
      const int distance = hamming(nodes_[c].bits, d);
      if (distance < best_distance) {
        best_distance = distance;
        best = c;
      }
    }
    n = best;
  }
  return nodes_[n].word;
}

BowVector BinaryVocabulary::transform(const cv::Mat& descriptors, std::vector<std::uint32_t>* words) const {
  BowVector bow;
  if (words) words->clear();
  if (empty() || descriptors.empty() || descriptors.type() != CV_8UC1 || descriptors.cols != kVocabularyDescriptorBytes)
    return bow;
  std::vector<std::uint32_t> found(static_cast<std::size_t>(descriptors.rows));
  for (int r = 0; r < descriptors.rows; ++r) found[r] = wordOf(descriptors.ptr<std::uint8_t>(r));
  if (words) *words = found;
  // Term frequency times idf; the 1/n of the term frequency cancels in the L1 normalisation.
  std::sort(found.begin(), found.end());
  double total = 0.0;
  for (std::size_t i = 0; i < found.size();) {
    std::size_t j = i;
    while (j < found.size() && found[j] == found[i]) ++j;
    const float value = static_cast<float>(j - i) * word_weights_[found[i]];
    if (value > 0.0f) {
      bow.entries.emplace_back(found[i], value);
      total += value;
    }
    i = j;
  }
  if (total <= 0.0) {
    bow.entries.clear();  // only words that every training image has: nothing that tells places apart
    return bow;
  }
  for (auto& e : bow.entries) e.second = static_cast<float>(e.second / total);
  return bow;
}

double BinaryVocabulary::score(const BowVector& a, const BowVector& b) {
  // 1 - |a - b|_1 / 2 equals the sum over common words of min(a_i, b_i) for L1-normalised vectors.
  double s = 0.0;
  auto i = a.entries.begin(), j = b.entries.begin();
  while (i != a.entries.end() && j != b.entries.end()) {
    if (i->first < j->first) {
      ++i;
    } else if (j->first < i->first) {
      ++j;
    } else {
      s += std::min(i->second, j->second);
      ++i;
      ++j;
    }
  }
  return std::min(1.0, s);
}

std::string BinaryVocabulary::serialize() const {
  std::string out;
  const std::size_t count = nodes_.empty() ? 0 : nodes_.size() - 1;
  out.reserve(kHeaderBytes + count * kNodeBytes + kTrailerBytes);
  out.append(kMagic, sizeof(kMagic));
  putU32(out, kVersion);
  putU32(out, static_cast<std::uint32_t>(branching_));
  putU32(out, static_cast<std::uint32_t>(depth_));
  putU32(out, kVocabularyDescriptorBytes);
  putU32(out, static_cast<std::uint32_t>(count));
  putU32(out, static_cast<std::uint32_t>(word_nodes_.size()));
  for (std::size_t n = 1; n < nodes_.size(); ++n) {
    const Node& node = nodes_[n];
    putU32(out, node.parent);
    out.push_back(node.child_count == 0 ? 1 : 0);
    out.append(reinterpret_cast<const char*>(node.bits), kVocabularyDescriptorBytes);
    const float weight = node.child_count == 0 ? word_weights_[node.word] : 0.0f;
    std::uint32_t raw;
    std::memcpy(&raw, &weight, 4);
    putU32(out, raw);
  }
  putU64(out, fnv1a(out, out.size()));
  return out;
}

std::string BinaryVocabulary::parse(const std::string& bytes) {
  if (bytes.size() < kHeaderBytes + kTrailerBytes)
    return "truncated: " + std::to_string(bytes.size()) + " bytes, a vocabulary header alone takes " +
           std::to_string(kHeaderBytes + kTrailerBytes);
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) return "not a kinect_vo vocabulary (wrong magic)";
  const std::uint32_t version = getU32(bytes, 8), k = getU32(bytes, 12), levels = getU32(bytes, 16),
                      descriptor_bytes = getU32(bytes, 20), node_count = getU32(bytes, 24),
                      word_count = getU32(bytes, 28);
  if (version != kVersion) return "unsupported vocabulary version " + std::to_string(version);
  if (descriptor_bytes != kVocabularyDescriptorBytes)
    return "descriptor size " + std::to_string(descriptor_bytes) + " bytes, only 32 (ORB) is supported";
  if (k < 2 || k > 64) return "branching " + std::to_string(k) + " outside 2..64";
  if (levels < 1 || levels > 8) return "depth " + std::to_string(levels) + " outside 1..8";
  const std::uint64_t max_nodes = maxTreeNodes(k, levels);
  if (node_count < 1 || node_count > max_nodes || node_count > kMaxNodes)
    return "node count " + std::to_string(node_count) + " impossible for branching " + std::to_string(k) +
           " and depth " + std::to_string(levels);
  const std::uint64_t expected = kHeaderBytes + std::uint64_t{node_count} * kNodeBytes + kTrailerBytes;
  if (bytes.size() != expected)
    return std::string(bytes.size() < expected ? "truncated" : "trailing bytes") + ": " + std::to_string(bytes.size()) +
           " bytes, " + std::to_string(node_count) + " nodes need " + std::to_string(expected);
  if (word_count < 1 || word_count > node_count)
    return "word count " + std::to_string(word_count) + " impossible for " + std::to_string(node_count) + " nodes";
  if (getU64(bytes, bytes.size() - kTrailerBytes) != fnv1a(bytes, bytes.size() - kTrailerBytes))
    return "checksum mismatch (the file is damaged)";

  std::vector<Node> nodes(std::size_t{node_count} + 1);
  std::vector<std::uint32_t> word_nodes;
  std::vector<float> weights;
  word_nodes.reserve(word_count);
  weights.reserve(word_count);
  std::vector<std::uint8_t> node_depth(nodes.size(), 0);
  std::vector<bool> is_leaf(nodes.size(), false);
  std::uint32_t previous_parent = 0;
  for (std::uint32_t i = 1; i <= node_count; ++i) {
    const std::size_t at = kHeaderBytes + std::size_t{i - 1} * kNodeBytes;
    const std::uint32_t parent = getU32(bytes, at);
    const std::uint8_t leaf = static_cast<std::uint8_t>(bytes[at + 4]);
    float weight;
    const std::uint32_t raw = getU32(bytes, at + 5 + kVocabularyDescriptorBytes);
    std::memcpy(&weight, &raw, 4);
    const std::string where = "node " + std::to_string(i) + ": ";
    if (parent >= i) return where + "parent " + std::to_string(parent) + " is not an earlier node";
    if (parent < previous_parent) return where + "nodes not in breadth-first order";
    if (parent != 0 && is_leaf[parent]) return where + "parent " + std::to_string(parent) + " is a leaf";
    if (leaf > 1) return where + "leaf flag " + std::to_string(leaf);
    Node& p = nodes[parent];
    if (p.child_count == 0) p.first_child = i;
    if (++p.child_count > k)
      return where + "more than " + std::to_string(k) + " children of node " + std::to_string(parent);
    node_depth[i] = static_cast<std::uint8_t>(node_depth[parent] + 1);
    if (node_depth[i] > levels) return where + "deeper than " + std::to_string(levels) + " levels";
    if (!std::isfinite(weight) || weight < 0.0f || weight > kMaxWeight)
      return where + "weight " + std::to_string(weight) + " outside 0.." + std::to_string(kMaxWeight);
    if (!leaf && weight != 0.0f) return where + "an inner node with a weight";
    Node& node = nodes[i];
    std::memcpy(node.bits, bytes.data() + at + 5, kVocabularyDescriptorBytes);
    node.parent = parent;
    is_leaf[i] = leaf == 1;
    if (leaf) {
      if (word_nodes.size() >= word_count)
        return where + "more leaves than the " + std::to_string(word_count) + " words";
      node.word = static_cast<std::uint32_t>(word_nodes.size());
      word_nodes.push_back(i);
      weights.push_back(weight);
    }
    previous_parent = parent;
  }
  if (word_nodes.size() != word_count)
    return std::to_string(word_nodes.size()) + " leaves for " + std::to_string(word_count) + " words";
  // Every inner node needs a child, or a descriptor's descent would end without a word.
  for (std::uint32_t i = 0; i <= node_count; ++i)
    if ((i == 0 || !is_leaf[i]) && nodes[i].child_count == 0)
      return "node " + std::to_string(i) + " is an inner node without children";
  branching_ = static_cast<int>(k);
  depth_ = static_cast<int>(levels);
  nodes_ = std::move(nodes);
  word_nodes_ = std::move(word_nodes);
  word_weights_ = std::move(weights);
  return "";
}

std::string BinaryVocabulary::save(const std::string& path) const {
  if (empty()) return "cannot save an empty vocabulary";
  return octomap_sink::writeFileAtomically(path, serialize());
}

std::string BinaryVocabulary::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return path + ": cannot open";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return path + ": cannot read";
  if (static_cast<std::uint64_t>(size) > kMaxFileBytes)
    return path + ": " + std::to_string(size) + " bytes, more than a vocabulary may have (" +
           std::to_string(kMaxFileBytes) + ")";
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(&bytes[0], size)) return path + ": cannot read";
  const std::string problem = parse(bytes);
  return problem.empty() ? "" : path + ": " + problem;
}

}  // namespace kinect_vo
