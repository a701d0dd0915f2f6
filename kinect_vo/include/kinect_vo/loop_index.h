#pragma once
// The keyframe database of loop detection by appearance: bag-of-words vectors of keyframes with an inverted
// file (per word, the keyframes that have it), queried for the earlier keyframes that look most like a new one.
// It proposes candidates only; the back-end verifies them geometrically (RANSAC and refinement).

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "kinect_vo/binary_vocabulary.h"

namespace kinect_vo {

struct LoopQueryParams {
  std::size_t max_results = 3;  ///< candidates returned at most [-]
  /// Keyframes younger than this relative to the query's stamp are never candidates: they are the recent
  /// track, which the odometry already links [s].
  double min_age_s = 3.0;
  /// Besides min_age_s, the newest this many keyframes of the database are never candidates [-].
  std::size_t exclude_newest = 0;
  /// Candidates need a normalised score (see LoopCandidate) of at least this [-].
  double min_normalised_score = 0.0;
  /// When the query's score against its predecessor is below this, the normalisation would divide by noise
  /// (a blurred or featureless keyframe): the query returns nothing [-].
  double min_predecessor_score = 0.005;
  /// Group candidates whose keyframes lie within this many seconds of each other (consecutive views of one
  /// place), rank the groups by their summed normalised score and return each group's best keyframe; 0 = no
  /// grouping [s]. Grouping keeps one place from filling every result slot and favours a place several
  /// keyframes agree on over a single look-alike. Off by default: with keyframes every 0.17 s on tum_fr1_rpy_a
  /// (kinect_vo_loop_index_bench) it changed no top-1 answer at a useful threshold and only merged the top 3
  /// into one place; it pays when keyframes are sparse and places many (a building, not a room).
  double group_window_s = 0.0;
};

struct LoopCandidate {
  std::int64_t keyframe_id = 0;
  double stamp = 0.0;  ///< the candidate keyframe's stamp [s]
  double score = 0.0;  ///< L1 score against the query, 0..1 [-]
  /// score / (the query's score against its predecessor keyframe) [-]. Raw scores depend on the scene (how
  /// many features, how distinctive their words): a textured room scores higher everywhere than a bare wall. The
  /// keyframe just before the query sees almost the same view, so its score is what this place can reach; the
  /// ratio makes one threshold mean the same in every scene (the normalisation of Galvez-Lopez and Tardos). It
  /// can exceed 1 when the candidate looks more like the query than its predecessor does.
  double normalised_score = 0.0;
  double group_score = 0.0;  ///< summed normalised score of the candidate's group (= normalised_score without grouping)
  std::size_t group_size = 1;  ///< keyframes in the group [-]
};

class LoopIndex {
 public:
  /// Adds a keyframe. Stamps must not decrease (keyframes arrive in time order); ids are the caller's and must be
  /// unique. Returns an empty string on success, else why not (the index is then unchanged).
  std::string add(std::int64_t keyframe_id, double stamp, const BowVector& bow);

  /// The earlier keyframes that look most like `bow` (a keyframe at `stamp`, normally not yet added), best
  /// first. The predecessor used for the normalisation is the newest keyframe older than `stamp`. Cost: the
  /// lengths of the inverted lists of the query's words, plus one pass over the database.
  std::vector<LoopCandidate> query(const BowVector& bow, double stamp,
                                   const LoopQueryParams& params = LoopQueryParams()) const;

  /// The query's L1 score against the newest keyframe older than `stamp` (0 when there is none).
  double predecessorScore(const BowVector& bow, double stamp) const;

  std::size_t size() const { return keyframes_.size(); }
  void clear();

 private:
  struct Keyframe {
    std::int64_t id;
    double stamp;
    BowVector bow;
  };
  std::vector<Keyframe> keyframes_;
  // inverted_[word]: (keyframe index, value) in index order.
  std::vector<std::vector<std::pair<std::uint32_t, float>>> inverted_;
};

}  // namespace kinect_vo
