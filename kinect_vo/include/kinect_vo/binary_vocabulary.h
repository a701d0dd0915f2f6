#pragma once
// A hierarchical vocabulary of 256-bit binary descriptors (ORB) for recognising places by appearance: a tree of
// k-majority clusters (k-means with the Hamming distance and bitwise-majority centres), whose leaves are the
// words, weighted by their inverse document frequency in the training images. transform() turns the
// descriptors of one image into a sparse, L1-normalised TF-IDF bag-of-words vector; score() compares two.
// The method is the one of Galvez-Lopez and Tardos, "Bags of Binary Words for Fast Place Recognition in Image
// Sequences" (IEEE T-RO 2012); the implementation and the file format are the project's own.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace kinect_vo {

/// The bytes of one descriptor the vocabulary works on (ORB: 256 bits).
constexpr int kVocabularyDescriptorBytes = 32;

/// A sparse bag-of-words vector: (word id, value) sorted by word id, each word once, values > 0 and summing to 1
/// (empty for an image without a known word).
struct BowVector {
  std::vector<std::pair<std::uint32_t, float>> entries;
  bool empty() const { return entries.empty(); }
};

struct VocabularyParams {
  int branching = 10;       ///< children per node, k [-] (2..64)
  int depth = 4;            ///< levels below the root, L [-] (1..8); at most k^L words
  int max_iterations = 15;  ///< k-majority rounds per node [-] (stops earlier when no assignment changes)
  int attempts = 3;         ///< seedings per node [-]; the clustering with the least summed distance is kept
  std::uint32_t seed = 1;   ///< k-means++ seeding [-]; same seed and data give the same vocabulary
};

class BinaryVocabulary {
 public:
  /// Trains the tree on the descriptors of the training images (`images[i]`: CV_8UC1, one 32-byte descriptor
  /// per row; other widths are refused) and the word weights on the same images: idf(w) = ln(N / n_w) with N
  /// images and n_w of them containing word w. Returns an empty string on success, else why not (no
  /// descriptors, wrong width, parameters out of range); then the vocabulary is left empty.
  std::string train(const std::vector<cv::Mat>& images, const VocabularyParams& params = VocabularyParams());

  /// The L1-normalised TF-IDF vector of an image's descriptors (rows of a CV_8UC1 Mat with 32 columns). When
  /// `words` is given, it receives the word of every row (for matching features by word later). Empty for an
  /// empty vocabulary or descriptors of another width (then `words` is empty too).
  BowVector transform(const cv::Mat& descriptors, std::vector<std::uint32_t>* words = nullptr) const;

  /// The word of one descriptor (32 bytes): down the tree, the nearest child by Hamming distance at each level.
  /// Only for a non-empty vocabulary.
  std::uint32_t wordOf(const std::uint8_t* descriptor) const;

  /// Similarity of two L1-normalised vectors, 1 - |a - b|_1 / 2, in [0, 1] (1: the same distribution).
  static double score(const BowVector& a, const BowVector& b);

  bool empty() const { return word_nodes_.empty(); }
  std::size_t wordCount() const { return word_nodes_.size(); }
  std::size_t nodeCount() const { return nodes_.size(); }
  int branching() const { return branching_; }
  int depth() const { return depth_; }
  float wordWeight(std::uint32_t word) const { return word < word_weights_.size() ? word_weights_[word] : 0.0f; }

  /// The binary file (little-endian): "KVBOWVOC", u32 version (1), u32 k, u32 L, u32 descriptor bytes (32),
  /// u32 node count (without the root), u32 word count, then per node in breadth-first order: u32 parent
  /// (0 = the root, else 1 + the parent's index in this list), u8 leaf flag, 32 descriptor bytes, f32 weight
  /// (the leaf's idf, 0 for inner nodes); then u64 FNV-1a of everything before it.
  std::string serialize() const;
  /// Reads serialize()'s bytes. Refused with the reason (and the vocabulary left as it was): a truncated or
  /// over-long file, a wrong magic, version or descriptor size, k or L out of range, a node count that does not
  /// fit the bytes or exceeds the k^1 + ... + k^L nodes a tree can have, a parent that is not an earlier inner
  /// node, more than k children, a leaf count that is not the word count, a weight that is negative or not
  /// finite, a checksum that does not match. Counts are checked against the size before anything is allocated.
  std::string parse(const std::string& bytes);

  /// serialize() written through octomap_sink::writeFileAtomically; the reason on failure.
  std::string save(const std::string& path) const;
  /// Reads the file (at most 64 MB) and parse()s it; the reason on failure, prefixed by the path.
  std::string load(const std::string& path);

 private:
  struct Node {
    std::uint64_t bits[4] = {0, 0, 0, 0};  // the centre
    std::uint32_t first_child = 0;         // index into nodes_ (children are contiguous)
    std::uint32_t child_count = 0;         // 0 for a leaf
    std::uint32_t word = 0;                // for leaves
    std::uint32_t parent = 0;              // 0 = the root (for serialisation)
  };
  int branching_ = 0;
  int depth_ = 0;
  // nodes_[0] is the root (no centre); its children and theirs follow breadth-first.
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> word_nodes_;
  std::vector<float> word_weights_;
};

}  // namespace kinect_vo
