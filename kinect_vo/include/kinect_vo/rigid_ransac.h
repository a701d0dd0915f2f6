#pragma once
// The thesis's modified RANSAC over 3D-3D correspondences (appendix 2), fits by Eigen::umeyama.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace kinect_vo {

struct RansacParams {
  int base_size = 7;               ///< correspondences per hypothesis [-] (thesis tested 5-8, chose 7)
  double inlier_threshold = 0.10;  ///< inlier if |T*src - dst| is below this [m]
  int min_iterations = 60;         ///< no early stop before this many hypotheses [-]
  int max_iterations = 1000;       ///< hard cap on hypotheses [-]
  int min_correspondences = 5;     ///< fewer: no estimate, LOST [-]
  /// Fewer inliers than this in the best hypothesis: no estimate, LOST [-].
  int min_inliers = 5;
  /// How RANSAC decides it has seen enough hypotheses (both only after min_iterations).
  /// kRunningMean (the thesis's rule): stop when the current hypothesis's inlier ratio exceeds the running
  /// mean of all ratios so far. With 93-98 % inliers nearly every hypothesis ties the mean, so many frames
  /// run to max_iterations. kAdaptive: stop once enough hypotheses were drawn that an all-inlier base was
  /// seen with probability `confidence`, given the best inlier ratio so far (consensus is typical).
  enum class EarlyStop { kRunningMean, kAdaptive };
  EarlyStop early_stop = EarlyStop::kRunningMean;
  double confidence = 0.999;  ///< kAdaptive: probability of having drawn one all-inlier base [-]
  std::uint32_t seed = 42;    ///< random seed [-] (runs are reproducible per seed)
};

struct RansacResult {
  bool valid = false;  ///< false: too few correspondences, degenerate, or too few inliers
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  ///< maps src onto dst [m]
  std::vector<int> inliers;                                     ///< indices into the correspondence list
  int iterations = 0;                                           ///< hypotheses evaluated [-]
  double inlier_ratio = 0.0;                                    ///< inliers / correspondences of the final fit [-]
};

/// Least-squares rigid transform mapping `src` onto `dst` (Eigen::umeyama, no scale) over the given indices
/// (all when empty). Returns false when the points are degenerate (coincident or collinear, spread below
/// 5 mm across the second axis) or the result is not finite.
bool fitRigid(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst,
              const std::vector<int>& indices, Eigen::Isometry3d& transform);

/// Finds the rigid transform dst ~ T * src over correspondences src[i] <-> dst[i] that most points agree
/// with. With 5 or 6 correspondences (fewer than base_size) the single hypothesis is all of them.
/// The final transform is refit on all inliers of the best hypothesis. Keeps its random engine between
/// calls (seeded once), so a run is reproducible.
class RigidRansac {
 public:
  explicit RigidRansac(const RansacParams& params = RansacParams());

  RansacResult estimate(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst);

  const RansacParams& params() const { return params_; }

 private:
  /// Hypotheses needed to draw one all-inlier base of `base` points with probability `confidence` when a
  /// fraction `inlier_ratio` of the correspondences are inliers [-].
  int requiredIterations(double inlier_ratio, int base) const;
  int countInliers(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst,
                   const Eigen::Isometry3d& transform, std::vector<int>* inliers) const;

  RansacParams params_;
  std::mt19937 rng_;
  std::vector<int> sample_;
  std::vector<int> pool_;
  std::vector<int> scratch_inliers_;
};

}  // namespace kinect_vo
