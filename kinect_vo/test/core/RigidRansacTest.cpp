#include <random>

#include <gtest/gtest.h>

#include "kinect_vo/rigid_ransac.h"

using kinect_vo::RansacParams;
using kinect_vo::RigidRansac;

namespace {

Eigen::Isometry3d knownTransform() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.3, -0.05, 0.12);
  return t;
}

// Points in a Kinect-like volume, dst = T * src (+ noise); the last `outliers` dst are replaced by random points.
void makeCorrespondences(int n, int outliers, double noise, std::vector<Eigen::Vector3f>& src,
                         std::vector<Eigen::Vector3f>& dst, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(-1.5f, 1.5f), y(-1.0f, 1.0f), z(0.8f, 4.0f);
  std::normal_distribution<float> jitter(0.0f, static_cast<float>(noise > 0 ? noise : 1e-9));
  const Eigen::Isometry3d t = knownTransform();
  src.clear();
  dst.clear();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f p(x(rng), y(rng), z(rng));
    src.push_back(p);
    Eigen::Vector3f q = (t * p.cast<double>()).cast<float>() + Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng));
    if (i >= n - outliers) q = Eigen::Vector3f(x(rng), y(rng), z(rng));
    dst.push_back(q);
  }
}

}  // namespace

TEST(RigidRansac, RecoversKnownTransformUnderHalfOutliers) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(200, 100, 0.005, src, dst);
  RigidRansac ransac;
  const auto result = ransac.estimate(src, dst);
  ASSERT_TRUE(result.valid);
  const Eigen::Isometry3d error = knownTransform().inverse() * result.transform;
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle(), 0.5 * M_PI / 180.0);
  // The 100 true correspondences must all be inliers; random outliers rarely fall within 100 mm.
  EXPECT_GE(static_cast<int>(result.inliers.size()), 100);
  EXPECT_LE(static_cast<int>(result.inliers.size()), 110);
  EXPECT_LE(result.iterations, 1000);
}

TEST(RigidRansac, ExactDataGivesExactTransform) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(50, 0, 0.0, src, dst);
  RigidRansac ransac;
  const auto result = ransac.estimate(src, dst);
  ASSERT_TRUE(result.valid);
  EXPECT_TRUE(result.transform.isApprox(knownTransform(), 1e-4));
  EXPECT_EQ(result.inliers.size(), 50u);
}

TEST(RigidRansac, FewerThanFiveIsLostWithIdentity) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(4, 0, 0.0, src, dst);
  RigidRansac ransac;
  const auto result = ransac.estimate(src, dst);
  EXPECT_FALSE(result.valid);
  EXPECT_TRUE(result.transform.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(result.iterations, 0);
}

TEST(RigidRansac, FiveOrSixUseOneHypothesisOfAll) {
  for (int n : {5, 6}) {
    std::vector<Eigen::Vector3f> src, dst;
    makeCorrespondences(n, 0, 0.0, src, dst);
    RigidRansac ransac;
    const auto result = ransac.estimate(src, dst);
    ASSERT_TRUE(result.valid) << n;
    EXPECT_EQ(result.iterations, 1) << n;
    EXPECT_TRUE(result.transform.isApprox(knownTransform(), 1e-4)) << n;
  }
}

TEST(RigidRansac, DegenerateCollinearPointsAreRejected) {
  std::vector<Eigen::Vector3f> src, dst;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3f p(0.1f * i, 0.0f, 2.0f);  // a line: rotation about it is undetermined
    src.push_back(p);
    dst.push_back(p + Eigen::Vector3f(0.05f, 0.0f, 0.0f));
  }
  RigidRansac ransac;
  EXPECT_FALSE(ransac.estimate(src, dst).valid);
  // All points at one spot: same.
  std::vector<Eigen::Vector3f> same(20, Eigen::Vector3f(1, 1, 1));
  EXPECT_FALSE(ransac.estimate(same, same).valid);
}

TEST(RigidRansac, NonFiniteInputNeverYieldsNaN) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(40, 0, 0.0, src, dst);
  for (int i = 0; i < 40; i += 3) src[i] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  RigidRansac ransac;
  const auto result = ransac.estimate(src, dst);
  EXPECT_TRUE(result.transform.matrix().allFinite());
}

TEST(RigidRansac, SameSeedSameResult) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(120, 40, 0.01, src, dst);
  RansacParams params;
  params.seed = 11;
  RigidRansac a(params), b(params);
  const auto ra = a.estimate(src, dst), rb = b.estimate(src, dst);
  EXPECT_EQ(ra.iterations, rb.iterations);
  EXPECT_TRUE(ra.transform.isApprox(rb.transform));
}

TEST(RigidRansac, EarlyStopUsesRunningMeanAfterMinIterations) {
  std::vector<Eigen::Vector3f> src, dst;
  makeCorrespondences(200, 60, 0.01, src, dst);
  RigidRansac ransac;
  const auto result = ransac.estimate(src, dst);
  ASSERT_TRUE(result.valid);
  EXPECT_GE(result.iterations, 60);    // never before min_iterations
  EXPECT_LT(result.iterations, 1000);  // a hypothesis beats the running mean long before the cap
}
