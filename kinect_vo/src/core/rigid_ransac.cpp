#include "kinect_vo/rigid_ransac.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace kinect_vo {
namespace {

// Below this spread [m] along the second principal axis a point set is a line or a point: its rotation
// about that line is undetermined.
constexpr double kMinSpread = 0.005;

bool isDegenerate(const Eigen::Matrix3Xd& points) {
  const Eigen::Vector3d mean = points.rowwise().mean();
  const Eigen::Matrix3Xd centred = points.colwise() - mean;
  const Eigen::Matrix3d covariance = centred * centred.transpose() / static_cast<double>(points.cols());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance, Eigen::EigenvaluesOnly);
  // Eigenvalues ascend: [1] is the second largest.
  return !(solver.eigenvalues()[1] >= kMinSpread * kMinSpread);
}

}  // namespace

int RigidRansac::requiredIterations(double inlier_ratio, int base) const {
  const double all_inliers = std::pow(std::max(0.0, std::min(1.0, inlier_ratio)), base);
  if (all_inliers >= 1.0) return 1;
  if (all_inliers <= 0.0) return params_.max_iterations;
  const double needed = std::log(1.0 - params_.confidence) / std::log(1.0 - all_inliers);
  return static_cast<int>(std::min<double>(params_.max_iterations, std::ceil(needed)));
}

bool fitRigid(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst,
              const std::vector<int>& indices, Eigen::Isometry3d& transform) {
  const std::size_t n = indices.empty() ? src.size() : indices.size();
  if (n < 3 || src.size() != dst.size()) return false;
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = indices.empty() ? k : static_cast<std::size_t>(indices[k]);
    a.col(k) = src[i].cast<double>();
    b.col(k) = dst[i].cast<double>();
  }
  if (isDegenerate(a) || isDegenerate(b)) return false;
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
  if (!m.allFinite()) return false;
  transform.matrix() = m;
  return true;
}

RigidRansac::RigidRansac(const RansacParams& params) : params_(params), rng_(params.seed) {}

int RigidRansac::countInliers(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst,
                              const Eigen::Isometry3d& transform, std::vector<int>* inliers) const {
  const Eigen::Matrix3f r = transform.linear().cast<float>();
  const Eigen::Vector3f t = transform.translation().cast<float>();
  const float limit = static_cast<float>(params_.inlier_threshold * params_.inlier_threshold);
  int count = 0;
  if (inliers) inliers->clear();
  for (std::size_t i = 0; i < src.size(); ++i) {
    if ((r * src[i] + t - dst[i]).squaredNorm() < limit) {
      ++count;
      if (inliers) inliers->push_back(static_cast<int>(i));
    }
  }
  return count;
}

RansacResult RigidRansac::estimate(const std::vector<Eigen::Vector3f>& src, const std::vector<Eigen::Vector3f>& dst) {
  RansacResult result;
  const int n = static_cast<int>(std::min(src.size(), dst.size()));
  if (n < params_.min_correspondences || n < 3) return result;

  // With fewer correspondences than a base, the only hypothesis is all of them.
  const int base = std::min(params_.base_size, n);
  const int max_iterations = base == n ? 1 : std::max(1, params_.max_iterations);

  pool_.resize(n);
  int best_count = -1;
  Eigen::Isometry3d best_transform = Eigen::Isometry3d::Identity();
  double mean_ratio = 0.0;
  int iteration = 0;
  while (iteration < max_iterations) {
    ++iteration;
    // Partial Fisher-Yates: the first `base` entries of pool_ become a uniform sample without repeats.
    for (int i = 0; i < n; ++i) pool_[i] = i;
    for (int i = 0; i < base; ++i) {
      std::uniform_int_distribution<int> pick(i, n - 1);
      std::swap(pool_[i], pool_[pick(rng_)]);
    }
    sample_.assign(pool_.begin(), pool_.begin() + base);
    Eigen::Isometry3d hypothesis;
    if (!fitRigid(src, dst, sample_, hypothesis)) continue;
    const int count = countInliers(src, dst, hypothesis, nullptr);
    if (count > best_count) {
      best_count = count;
      best_transform = hypothesis;
    }
    const double ratio = static_cast<double>(count) / n;
    mean_ratio += (ratio - mean_ratio) / iteration;
    if (iteration < params_.min_iterations) continue;
    if (params_.early_stop == RansacParams::EarlyStop::kRunningMean) {
      // The thesis's stop: a hypothesis better than the typical one so far ends it.
      if (ratio > mean_ratio) break;
    } else if (iteration >= requiredIterations(static_cast<double>(best_count) / n, base)) {
      break;
    }
  }
  result.iterations = iteration;
  if (best_count < params_.min_inliers) return result;

  countInliers(src, dst, best_transform, &scratch_inliers_);
  Eigen::Isometry3d refined;
  if (!fitRigid(src, dst, scratch_inliers_, refined)) return result;
  result.transform = refined;
  countInliers(src, dst, refined, &result.inliers);
  if (static_cast<int>(result.inliers.size()) < params_.min_inliers) return result;
  result.inlier_ratio = static_cast<double>(result.inliers.size()) / n;
  result.valid = true;
  return result;
}

}  // namespace kinect_vo
