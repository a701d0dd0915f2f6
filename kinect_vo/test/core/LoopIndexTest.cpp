#include <algorithm>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "kinect_vo/binary_vocabulary.h"
#include "kinect_vo/loop_index.h"
#include "synthetic_descriptors.h"

namespace kinect_vo {
namespace {

using test::ClusteredDescriptors;

// A walk through 20 places, 2 s apart, each seen by two keyframes 0.5 s apart; a place shows 25 of the 100 sub-clusters
// (the words), chosen at random, so places share some words as rooms share furniture.
struct Walk {
  ClusteredDescriptors data;
  BinaryVocabulary vocabulary;
  std::vector<std::vector<int>> places;

  Walk() {
    std::vector<cv::Mat> training;
    for (int i = 0; i < 40; ++i) training.push_back(data.image(randomPlace(), 6));
    VocabularyParams params;
    params.depth = 2;
    EXPECT_EQ(vocabulary.train(training, params), "");
    for (int p = 0; p < 20; ++p) places.push_back(randomPlace());
  }
  std::vector<int> randomPlace() {
    std::vector<int> all(ClusteredDescriptors::kClusters);
    for (int i = 0; i < ClusteredDescriptors::kClusters; ++i) all[i] = i;
    std::shuffle(all.begin(), all.end(), data.rng());
    return std::vector<int>(all.begin(), all.begin() + 25);
  }
  // A view of place p: every word with 1..4 features, and 5 features of words the place does not have (a passer-by).
  BowVector view(int p) {
    cv::Mat d;
    for (int c : places[p]) d.push_back(data.sample(c, std::uniform_int_distribution<int>(1, 4)(data.rng())));
    for (int i = 0; i < 5; ++i) d.push_back(data.sample(std::uniform_int_distribution<int>(0, 99)(data.rng()), 1));
    return vocabulary.transform(d);
  }
  // Keyframes 2p and 2p + 1 see place p, at 2p and 2p + 0.5 s.
  void fill(LoopIndex& index) {
    for (int p = 0; p < 20; ++p)
      for (int j = 0; j < 2; ++j) ASSERT_EQ(index.add(2 * p + j, 2.0 * p + 0.5 * j, view(p)), "");
  }
};

TEST(LoopIndex, RanksTheRevisitedPlaceFirst) {
  Walk walk;
  LoopIndex index;
  walk.fill(index);
  ASSERT_EQ(index.size(), 40u);
  LoopQueryParams params;
  params.group_window_s = 0.0;
  // Back at each of the first 18 places (the last ones are too recent for min_age_s = 3 s at t = 40 s).
  for (int p = 0; p < 18; ++p) {
    const BowVector q = walk.view(p);
    const std::vector<LoopCandidate> c = index.query(q, 40.0, params);
    ASSERT_FALSE(c.empty()) << "place " << p;
    EXPECT_TRUE(c[0].keyframe_id == 2 * p || c[0].keyframe_id == 2 * p + 1)
        << "place " << p << ": " << c[0].keyframe_id;
    ASSERT_EQ(c.size(), 3u);
    EXPECT_GE(c[0].score, c[1].score);
    EXPECT_GE(c[1].score, c[2].score);
    // Both keyframes of the place rank above every other place.
    EXPECT_TRUE(c[1].keyframe_id == 2 * p || c[1].keyframe_id == 2 * p + 1)
        << "place " << p << ": " << c[1].keyframe_id;
    // The normalisation: the score against the predecessor (keyframe 39, place 19) is the denominator.
    const double predecessor = index.predecessorScore(q, 40.0);
    EXPECT_GT(predecessor, 0.0);
    EXPECT_NEAR(c[0].normalised_score * predecessor, c[0].score, 0.02);
    EXPECT_GT(c[0].normalised_score, 1.0) << "the place looks more like its old view than like the last place";
  }
}

TEST(LoopIndex, ExcludesRecentKeyframes) {
  Walk walk;
  LoopIndex index;
  walk.fill(index);
  const BowVector last = walk.view(19);
  LoopQueryParams params;
  params.group_window_s = 0.0;
  params.min_age_s = 0.0;
  params.min_predecessor_score = 0.0;
  // Without exclusion the newest keyframes (the same place) win ...
  std::vector<LoopCandidate> c = index.query(last, 38.6, params);
  ASSERT_FALSE(c.empty());
  EXPECT_GE(c[0].keyframe_id, 38);
  // ... within the time window they are never candidates ...
  params.min_age_s = 3.0;
  c = index.query(last, 38.6, params);
  for (const LoopCandidate& x : c) EXPECT_LE(x.stamp, 38.6 - 3.0) << x.keyframe_id;
  // ... nor when the newest N are excluded.
  params.min_age_s = 0.0;
  params.exclude_newest = 10;
  params.max_results = 40;
  c = index.query(last, 38.6, params);
  ASSERT_FALSE(c.empty());
  for (const LoopCandidate& x : c) EXPECT_LT(x.keyframe_id, 30) << x.keyframe_id;
  // Everything excluded: nothing.
  params.exclude_newest = 40;
  EXPECT_TRUE(index.query(last, 38.6, params).empty());
  params.exclude_newest = 0;
  params.min_age_s = 100.0;
  EXPECT_TRUE(index.query(last, 38.6, params).empty());
}

TEST(LoopIndex, ThresholdsAndPredecessor) {
  Walk walk;
  LoopIndex index;
  walk.fill(index);
  LoopQueryParams params;
  params.group_window_s = 0.0;
  params.max_results = 40;
  const BowVector q = walk.view(3);
  const std::vector<LoopCandidate> all = index.query(q, 40.0, params);
  ASSERT_GE(all.size(), 3u);
  params.min_normalised_score = all[1].normalised_score;
  const std::vector<LoopCandidate> strong = index.query(q, 40.0, params);
  ASSERT_GE(strong.size(), 2u);
  for (const LoopCandidate& c : strong) EXPECT_GE(c.normalised_score, all[1].normalised_score);
  EXPECT_LT(strong.size(), all.size());
  // A query that hardly resembles its predecessor is not normalised by noise: no candidates.
  params.min_normalised_score = 0.0;
  params.min_predecessor_score = 0.99;
  EXPECT_TRUE(index.query(q, 40.0, params).empty());
  // Before the first keyframe there is no predecessor.
  params.min_predecessor_score = 0.005;
  EXPECT_TRUE(index.query(q, -1.0, params).empty());
  EXPECT_TRUE(index.query(BowVector(), 40.0, params).empty());
}

TEST(LoopIndex, GroupsConsecutiveKeyframesOfOnePlace) {
  Walk walk;
  LoopIndex index;
  walk.fill(index);
  LoopQueryParams params;
  params.group_window_s = 0.6;  // the two keyframes of a place (0.5 s apart), not the next place (1.5 s on)
  params.min_normalised_score = 0.0;
  const std::vector<LoopCandidate> c = index.query(walk.view(6), 40.0, params);
  ASSERT_FALSE(c.empty());
  EXPECT_TRUE(c[0].keyframe_id == 12 || c[0].keyframe_id == 13) << c[0].keyframe_id;
  EXPECT_EQ(c[0].group_size, 2u);
  EXPECT_GT(c[0].group_score, c[0].normalised_score);
  // One result per group: the place's second keyframe does not take a slot.
  std::set<std::int64_t> places;
  for (const LoopCandidate& x : c) EXPECT_TRUE(places.insert(x.keyframe_id / 2).second) << x.keyframe_id;
}

TEST(LoopIndex, RefusesBadKeyframes) {
  LoopIndex index;
  BowVector v;
  v.entries = {{3, 0.5f}, {8, 0.5f}};
  ASSERT_EQ(index.add(1, 10.0, v), "");
  EXPECT_NE(index.add(2, 9.0, v), "") << "stamps go back";
  EXPECT_NE(index.add(1, 11.0, v), "") << "the same keyframe twice";
  BowVector unsorted;
  unsorted.entries = {{8, 0.5f}, {3, 0.5f}};
  EXPECT_NE(index.add(3, 12.0, unsorted), "");
  BowVector negative;
  negative.entries = {{3, -0.5f}};
  EXPECT_NE(index.add(4, 12.0, negative), "");
  EXPECT_NE(index.add(5, std::nan(""), v), "");
  EXPECT_EQ(index.size(), 1u);
  index.clear();
  EXPECT_EQ(index.size(), 0u);
}

}  // namespace
}  // namespace kinect_vo
