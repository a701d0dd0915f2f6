#include "kinect_vo/loop_index.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace kinect_vo {

std::string LoopIndex::add(std::int64_t keyframe_id, double stamp, const BowVector& bow) {
  if (!std::isfinite(stamp)) return "keyframe " + std::to_string(keyframe_id) + ": stamp is not finite";
  if (!keyframes_.empty() && stamp < keyframes_.back().stamp)
    return "keyframe " + std::to_string(keyframe_id) + ": stamp " + std::to_string(stamp) +
           " before the newest keyframe's " + std::to_string(keyframes_.back().stamp);
  // Ids follow the stamps in every caller; a linear check would cost O(n) per add, so only the newest is compared
  // (a repeated id is then a repeated add of the same keyframe, the mistake that happens).
  if (!keyframes_.empty() && keyframes_.back().id == keyframe_id)
    return "keyframe " + std::to_string(keyframe_id) + " is already in the index";
  for (std::size_t i = 0; i < bow.entries.size(); ++i) {
    const float v = bow.entries[i].second;
    if (!(v > 0.0f) || !std::isfinite(v) || (i > 0 && bow.entries[i].first <= bow.entries[i - 1].first))
      return "keyframe " + std::to_string(keyframe_id) +
             ": not a bag-of-words vector (words unsorted or values not positive)";
  }
  const std::uint32_t index = static_cast<std::uint32_t>(keyframes_.size());
  keyframes_.push_back(Keyframe{keyframe_id, stamp, bow});
  for (const auto& e : bow.entries) {
    if (e.first >= inverted_.size()) inverted_.resize(std::size_t{e.first} + 1);
    inverted_[e.first].emplace_back(index, e.second);
  }
  return "";
}

void LoopIndex::clear() {
  keyframes_.clear();
  inverted_.clear();
}

double LoopIndex::predecessorScore(const BowVector& bow, double stamp) const {
  const auto newer = std::lower_bound(keyframes_.begin(), keyframes_.end(), stamp,
                                      [](const Keyframe& k, double t) { return k.stamp < t; });
  if (newer == keyframes_.begin()) return 0.0;
  return BinaryVocabulary::score(bow, std::prev(newer)->bow);
}

std::vector<LoopCandidate> LoopIndex::query(const BowVector& bow, double stamp, const LoopQueryParams& params) const {
  std::vector<LoopCandidate> out;
  if (keyframes_.empty() || bow.empty() || params.max_results == 0 || !std::isfinite(stamp)) return out;
  const double predecessor = predecessorScore(bow, stamp);
  if (predecessor < params.min_predecessor_score) return out;
  const double denominator = predecessor > 0.0 ? predecessor : 1.0;

  // Candidates are a prefix of the database: keyframes old enough and not among the newest.
  const double newest_allowed = stamp - params.min_age_s;
  std::size_t limit =
      static_cast<std::size_t>(std::upper_bound(keyframes_.begin(), keyframes_.end(), newest_allowed,
                                                [](double t, const Keyframe& k) { return t < k.stamp; }) -
                               keyframes_.begin());
  limit = std::min(limit, keyframes_.size() - std::min(keyframes_.size(), params.exclude_newest));
  if (limit == 0) return out;

  // Scores through the inverted file: only keyframes that share a word are touched (sum of min over common words,
  // which is the L1 score of two normalised vectors).
  std::vector<float> accumulated(limit, 0.0f);
  for (const auto& e : bow.entries) {
    if (e.first >= inverted_.size()) continue;
    for (const auto& posting : inverted_[e.first]) {
      if (posting.first >= limit) break;  // postings are in index order
      accumulated[posting.first] += std::min(e.second, posting.second);
    }
  }

  std::vector<LoopCandidate> passing;
  for (std::size_t i = 0; i < limit; ++i) {
    if (accumulated[i] <= 0.0f) continue;
    LoopCandidate c;
    c.keyframe_id = keyframes_[i].id;
    c.stamp = keyframes_[i].stamp;
    c.score = std::min(1.0, static_cast<double>(accumulated[i]));
    c.normalised_score = c.score / denominator;
    if (c.normalised_score < params.min_normalised_score) continue;
    c.group_score = c.normalised_score;
    passing.push_back(c);
  }
  if (passing.empty()) return out;

  const auto better = [](const LoopCandidate& a, const LoopCandidate& b) {
    if (a.group_score != b.group_score) return a.group_score > b.group_score;
    if (a.score != b.score) return a.score > b.score;
    return a.stamp < b.stamp;
  };
  if (params.group_window_s > 0.0) {
    // `passing` is in stamp order: a group runs while the next keyframe is within the window of the previous one.
    std::vector<LoopCandidate> groups;
    std::size_t begin = 0;
    while (begin < passing.size()) {
      std::size_t end = begin + 1;
      while (end < passing.size() && passing[end].stamp - passing[end - 1].stamp <= params.group_window_s) ++end;
      LoopCandidate best = passing[begin];
      double sum = 0.0;
      for (std::size_t i = begin; i < end; ++i) {
        sum += passing[i].normalised_score;
        if (passing[i].score > best.score) best = passing[i];
      }
      best.group_score = sum;
      best.group_size = end - begin;
      groups.push_back(best);
      begin = end;
    }
    passing.swap(groups);
  }
  const std::size_t n = std::min(params.max_results, passing.size());
  std::partial_sort(passing.begin(), passing.begin() + n, passing.end(), better);
  out.assign(passing.begin(), passing.begin() + n);
  return out;
}

}  // namespace kinect_vo
