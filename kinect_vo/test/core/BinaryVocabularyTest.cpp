#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <string>

#include <stdlib.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "kinect_vo/binary_vocabulary.h"
#include "synthetic_descriptors.h"

namespace kinect_vo {
namespace {

using test::ClusteredDescriptors;

// Training images: each sees 30 of the 100 sub-clusters (8 descriptors each), so every word has a weight.
std::vector<cv::Mat> trainingImages(ClusteredDescriptors& data, int count) {
  std::vector<cv::Mat> images;
  for (int i = 0; i < count; ++i) {
    std::vector<int> clusters;
    for (int c = 0; c < ClusteredDescriptors::kClusters; ++c)
      if ((c * 7 + i * 13) % 10 < 3) clusters.push_back(c);
    images.push_back(data.image(clusters, 8));
  }
  return images;
}

BinaryVocabulary trained(ClusteredDescriptors& data) {
  VocabularyParams params;
  params.branching = 10;
  params.depth = 2;
  BinaryVocabulary v;
  EXPECT_EQ(v.train(trainingImages(data, 20), params), "");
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

// Rewrites the trailing checksum, so a test reaches the check behind it.
std::string withChecksum(std::string bytes) {
  const std::uint64_t h = fnv1a(bytes, bytes.size() - 8);
  for (int i = 0; i < 8; ++i) bytes[bytes.size() - 8 + i] = static_cast<char>((h >> (8 * i)) & 0xff);
  return bytes;
}

void putU32(std::string& bytes, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

constexpr std::size_t kHeader = 32, kNode = 41;

TEST(BinaryVocabulary, OneWordPerClusterAndEveryDescriptorFindsItsClustersWord) {
  ClusteredDescriptors data;
  const BinaryVocabulary v = trained(data);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v.wordCount(), 100u);
  std::set<std::uint32_t> words;
  for (int c = 0; c < ClusteredDescriptors::kClusters; ++c) {
    const std::uint32_t word = v.wordOf(data.prototype(c).data());
    words.insert(word);
    // Fresh descriptors of the cluster (not those trained on) land on the prototype's word.
    const cv::Mat fresh = data.sample(c, 20);
    std::vector<std::uint32_t> found;
    const BowVector bow = v.transform(fresh, &found);
    ASSERT_EQ(found.size(), 20u);
    for (std::uint32_t w : found) EXPECT_EQ(w, word) << "cluster " << c;
    ASSERT_EQ(bow.entries.size(), 1u);
    EXPECT_EQ(bow.entries[0].first, word);
    EXPECT_FLOAT_EQ(bow.entries[0].second, 1.0f);
  }
  EXPECT_EQ(words.size(), 100u) << "two clusters share a word";
}

TEST(BinaryVocabulary, IdfWeightsAndNormalisedTfIdf) {
  ClusteredDescriptors data;
  const BinaryVocabulary v = trained(data);
  // Every training image sees 30 of 100 clusters, each cluster in 6 of the 20 images: idf = ln(20 / 6).
  for (int c = 0; c < ClusteredDescriptors::kClusters; ++c)
    EXPECT_NEAR(v.wordWeight(v.wordOf(data.prototype(c).data())), std::log(20.0 / 6.0), 1e-5) << "cluster " << c;
  // Three descriptors of one word and one of another: TF-IDF 3:1, normalised to 0.75 / 0.25.
  cv::Mat d = data.sample(4, 3);
  d.push_back(data.sample(50, 1));
  const BowVector bow = v.transform(d);
  ASSERT_EQ(bow.entries.size(), 2u);
  double sum = 0.0;
  for (const auto& e : bow.entries) {
    sum += e.second;
    EXPECT_NEAR(e.second, e.first == v.wordOf(data.prototype(4).data()) ? 0.75 : 0.25, 1e-6);
  }
  EXPECT_NEAR(sum, 1.0, 1e-6);
  EXPECT_LT(bow.entries[0].first, bow.entries[1].first);
}

TEST(BinaryVocabulary, WordInEveryTrainingImageHasNoWeight) {
  ClusteredDescriptors data;
  // Three well-separated clusters, three words: cluster 0 in every image, 50 and 99 in every other one.
  std::vector<cv::Mat> images;
  for (int i = 0; i < 10; ++i) images.push_back(data.image({0, i % 2 == 0 ? 50 : 99}, 4));
  VocabularyParams params;
  params.branching = 3;
  params.depth = 1;
  BinaryVocabulary v;
  ASSERT_EQ(v.train(images, params), "");
  ASSERT_EQ(v.wordCount(), 3u);
  EXPECT_FLOAT_EQ(v.wordWeight(v.wordOf(data.prototype(0).data())), 0.0f);
  EXPECT_NEAR(v.wordWeight(v.wordOf(data.prototype(50).data())), std::log(2.0), 1e-6);
  EXPECT_NEAR(v.wordWeight(v.wordOf(data.prototype(99).data())), std::log(2.0), 1e-6);
  EXPECT_TRUE(v.transform(data.sample(0, 5)).empty()) << "a word every place has tells no place apart";
  // ... and drops out of a vector that has other words.
  cv::Mat mixed = data.sample(0, 5);
  mixed.push_back(data.sample(50, 1));
  const BowVector bow = v.transform(mixed);
  ASSERT_EQ(bow.entries.size(), 1u);
  EXPECT_FLOAT_EQ(bow.entries[0].second, 1.0f);
}

TEST(BinaryVocabulary, ScoreIsOneForTheSameAndZeroForDisjointVectors) {
  BowVector a, b, c;
  a.entries = {{1, 0.5f}, {4, 0.25f}, {9, 0.25f}};
  b.entries = {{1, 0.25f}, {4, 0.25f}, {7, 0.5f}};
  c.entries = {{2, 1.0f}};
  EXPECT_NEAR(BinaryVocabulary::score(a, a), 1.0, 1e-6);
  EXPECT_NEAR(BinaryVocabulary::score(a, c), 0.0, 1e-6);
  // 1 - |a - b|_1 / 2 = 1 - (0.25 + 0 + 0.25 + 0.5) / 2 = 0.5
  EXPECT_NEAR(BinaryVocabulary::score(a, b), 0.5, 1e-6);
  EXPECT_NEAR(BinaryVocabulary::score(b, a), 0.5, 1e-6);
  EXPECT_EQ(BinaryVocabulary::score(a, BowVector()), 0.0);
}

TEST(BinaryVocabulary, TrainRefusesBadInput) {
  BinaryVocabulary v;
  EXPECT_NE(v.train({}), "");
  EXPECT_NE(v.train({cv::Mat(5, 61, CV_8UC1, cv::Scalar(1))}), "") << "AKAZE-sized descriptors";
  VocabularyParams bad;
  bad.branching = 1;
  EXPECT_NE(v.train({cv::Mat(5, 32, CV_8UC1, cv::Scalar(1))}, bad), "");
  EXPECT_TRUE(v.empty());
  EXPECT_TRUE(v.transform(cv::Mat(5, 32, CV_8UC1, cv::Scalar(1))).empty());
}

TEST(BinaryVocabulary, IdenticalDescriptorsMakeOneWord) {
  BinaryVocabulary v;
  ASSERT_EQ(v.train({cv::Mat(40, 32, CV_8UC1, cv::Scalar(7)), cv::Mat(10, 32, CV_8UC1, cv::Scalar(7))}), "");
  EXPECT_EQ(v.wordCount(), 1u);
  // A vocabulary that made it through train() also makes it through the file.
  BinaryVocabulary copy;
  EXPECT_EQ(copy.parse(v.serialize()), "");
}

TEST(BinaryVocabulary, FileRoundTrip) {
  ClusteredDescriptors data;
  const BinaryVocabulary v = trained(data);
  std::string dir_pattern = ::testing::TempDir() + "vocabulary_XXXXXX";
  ASSERT_NE(::mkdtemp(&dir_pattern[0]), nullptr);
  const std::string path = dir_pattern + "/words.voc";
  ASSERT_EQ(v.save(path), "");
  BinaryVocabulary loaded;
  ASSERT_EQ(loaded.load(path), "");
  EXPECT_EQ(loaded.wordCount(), v.wordCount());
  EXPECT_EQ(loaded.nodeCount(), v.nodeCount());
  EXPECT_EQ(loaded.branching(), 10);
  EXPECT_EQ(loaded.depth(), 2);
  EXPECT_EQ(loaded.serialize(), v.serialize());
  for (int c = 0; c < ClusteredDescriptors::kClusters; c += 7) {
    const cv::Mat d = data.sample(c, 5);
    const BowVector a = v.transform(d), b = loaded.transform(d);
    ASSERT_EQ(a.entries.size(), b.entries.size());
    for (std::size_t i = 0; i < a.entries.size(); ++i) {
      EXPECT_EQ(a.entries[i].first, b.entries[i].first);
      EXPECT_EQ(a.entries[i].second, b.entries[i].second);
    }
  }
  std::remove(path.c_str());
  ::rmdir(dir_pattern.c_str());
}

TEST(BinaryVocabulary, RefusesCorruptFilesWithAReason) {
  ClusteredDescriptors data;
  const std::string good = trained(data).serialize();
  ASSERT_EQ(good.size(), kHeader + 110 * kNode + 8);  // 10 + 100 nodes
  const auto refused = [](const std::string& bytes, const std::string& reason_part) {
    BinaryVocabulary v;
    const std::string problem = v.parse(bytes);
    EXPECT_NE(problem.find(reason_part), std::string::npos)
        << "got '" << problem << "', wanted '" << reason_part << "'";
    EXPECT_TRUE(v.empty()) << "a refused file must leave the vocabulary as it was";
  };
  refused("", "truncated");
  refused(good.substr(0, 20), "truncated");
  refused(good.substr(0, good.size() - 1), "truncated");
  refused(good.substr(0, kHeader + 50 * kNode + 8), "truncated");
  refused(good + "x", "trailing bytes");

  std::string bad = good;
  bad[0] = 'X';
  refused(bad, "wrong magic");
  bad = good;
  putU32(bad, 8, 2);
  refused(withChecksum(bad), "version");
  bad = good;
  putU32(bad, 20, 64);
  refused(withChecksum(bad), "descriptor size");
  bad = good;
  putU32(bad, 12, 1000);
  refused(withChecksum(bad), "branching");
  bad = good;
  putU32(bad, 16, 0);
  refused(withChecksum(bad), "depth");
  // Absurd counts are refused from the header, before anything is allocated.
  bad = good;
  putU32(bad, 24, 0xffffffffu);
  refused(withChecksum(bad), "node count");
  bad = good;
  putU32(bad, 24, 111);  // k = 10, L = 2 has at most 110 nodes
  refused(withChecksum(bad), "node count");
  bad = good;
  putU32(bad, 28, 0x7fffffffu);
  refused(withChecksum(bad), "word count");
  bad = good;
  putU32(bad, 28, 99);
  refused(withChecksum(bad), "words");
  // Damage inside the node list: the checksum sees it; with a matching checksum the structure checks do.
  bad = good;
  bad[kHeader + 5 * kNode + 10] ^= 0x10;
  refused(bad, "checksum");
  bad = good;
  putU32(bad, kHeader + 3 * kNode, 50);  // node 4's parent after it
  refused(withChecksum(bad), "not an earlier node");
  bad = good;
  putU32(bad, kHeader + 25 * kNode, 1);  // node 26 (a child of node 2) back to node 1: not breadth-first
  refused(withChecksum(bad), "breadth-first");
  bad = good;
  bad[kHeader + 0 * kNode + 4] = 1;  // node 1 a leaf although its children follow
  refused(withChecksum(bad), "is a leaf");
  bad = good;
  bad[kHeader + 0 * kNode + 4] = 7;
  refused(withChecksum(bad), "leaf flag");
  bad = good;
  const float nan = std::nanf("");
  std::uint32_t raw;
  std::memcpy(&raw, &nan, 4);
  putU32(bad, kHeader + 109 * kNode + 37, raw);
  refused(withChecksum(bad), "weight");
  bad = good;
  const float negative = -1.0f;
  std::memcpy(&raw, &negative, 4);
  putU32(bad, kHeader + 109 * kNode + 37, raw);
  refused(withChecksum(bad), "weight");
  // An inner node whose children are moved to another: it would end a descent without a word.
  bad = good;
  for (int n = 10; n < 20; ++n) putU32(bad, kHeader + n * kNode, 2);  // node 1's ten children now under node 2
  refused(withChecksum(bad), "children");
  // A refused file leaves a loaded vocabulary in place.
  BinaryVocabulary v;
  ASSERT_EQ(v.parse(good), "");
  EXPECT_NE(v.parse(good.substr(0, 100)), "");
  EXPECT_EQ(v.wordCount(), 100u);
}

TEST(BinaryVocabulary, LoadNamesThePath) {
  BinaryVocabulary v;
  const std::string problem = v.load(::testing::TempDir() + "no_such_vocabulary.voc");
  EXPECT_NE(problem.find("no_such_vocabulary.voc"), std::string::npos) << problem;
  EXPECT_TRUE(v.empty());
}

}  // namespace
}  // namespace kinect_vo
