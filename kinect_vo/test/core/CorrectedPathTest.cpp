// The corrected path (vo/path): poses follow their keyframe's correction when a snapshot comes, poses of keyframes
// the snapshot does not hold keep theirs, and the path keeps only its newest poses.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "kinect_vo/corrected_path.h"

using namespace kinect_vo;

namespace {

Eigen::Isometry3d pose(double x, double y, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, 0.0);
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

void addKeyframe(BackendSnapshot& s, std::int64_t id, const Eigen::Isometry3d& raw,
                 const Eigen::Isometry3d& corrected) {
  s.ids.push_back(id);
  s.stamps.push_back(static_cast<double>(id));
  s.raw.push_back(raw);
  s.corrected.push_back(corrected);
}

double distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

}  // namespace

TEST(CorrectedPath, PosesFollowTheirKeyframesCorrection) {
  CorrectedPath path(100);
  const Eigen::Isometry3d kf0 = pose(0, 0, 0), kf1 = pose(1, 0, 0.3);
  path.add(0.0, -1, pose(-0.1, 0, 0), Eigen::Isometry3d::Identity());  // before the first keyframe
  path.add(1.0, 0, kf0, Eigen::Isometry3d::Identity());
  path.add(1.5, 0, pose(0.5, 0.1, 0.1), Eigen::Isometry3d::Identity());
  path.add(2.0, 1, kf1, Eigen::Isometry3d::Identity());
  path.add(2.5, 1, pose(1.2, 0.2, 0.4), Eigen::Isometry3d::Identity());
  path.add(3.0, 7, pose(1.5, 0.2, 0.4), pose(0.01, 0, 0));  // a keyframe the snapshot does not hold yet

  BackendSnapshot s;
  s.revision = 3;
  const Eigen::Isometry3d correction1 = pose(0.05, -0.02, 0.02);  // keyframe 1 moved, keyframe 0 did not
  addKeyframe(s, 0, kf0, kf0);
  addKeyframe(s, 1, kf1, correction1 * kf1);
  EXPECT_EQ(path.apply(s), 4u);

  const auto& p = path.poses();
  ASSERT_EQ(p.size(), 6u);
  EXPECT_LT(distance(p[0].map_T_pose, pose(-0.1, 0, 0)), 1e-12);
  EXPECT_LT(distance(p[2].map_T_pose, p[2].fixed_T_pose), 1e-12);
  EXPECT_LT(distance(p[3].map_T_pose, correction1 * kf1), 1e-12);
  EXPECT_LT(distance(p[4].map_T_pose, correction1 * pose(1.2, 0.2, 0.4)), 1e-12);
  EXPECT_LT(distance(p[5].map_T_pose, pose(0.01, 0, 0) * pose(1.5, 0.2, 0.4)), 1e-12);  // as it came
  // The raw poses never change: the next snapshot starts from them, not from the last correction.
  EXPECT_LT(distance(p[4].fixed_T_pose, pose(1.2, 0.2, 0.4)), 1e-12);
}

TEST(CorrectedPath, ANewerSnapshotReplacesTheCorrectionInsteadOfAddingToIt) {
  CorrectedPath path(10);
  const Eigen::Isometry3d kf = pose(2, 1, 1.0);
  path.add(1.0, 4, kf, Eigen::Isometry3d::Identity());
  BackendSnapshot first, second;
  addKeyframe(first, 4, kf, pose(0.3, 0, 0) * kf);
  addKeyframe(second, 4, kf, pose(0.1, 0, 0) * kf);
  path.apply(first);
  path.apply(second);
  EXPECT_LT(distance(path.poses()[0].map_T_pose, pose(0.1, 0, 0) * kf), 1e-12);
}

TEST(CorrectedPath, NonFiniteCorrectionsLeaveThePosesAlone) {
  CorrectedPath path(10);
  path.add(1.0, 0, pose(1, 0, 0), Eigen::Isometry3d::Identity());
  BackendSnapshot s;
  Eigen::Isometry3d broken = pose(1, 0, 0);
  broken.translation().x() = std::numeric_limits<double>::quiet_NaN();
  addKeyframe(s, 0, pose(1, 0, 0), broken);
  EXPECT_EQ(path.apply(s), 0u);
  EXPECT_TRUE(path.poses()[0].map_T_pose.matrix().allFinite());
  EXPECT_EQ(path.apply(BackendSnapshot()), 0u);  // an empty snapshot (a back-end that was reset) moves nothing
}

TEST(CorrectedPath, KeepsOnlyTheNewestPoses) {
  CorrectedPath path(3);
  for (int i = 0; i < 5; ++i) path.add(i, i, pose(i, 0, 0), Eigen::Isometry3d::Identity());
  ASSERT_EQ(path.poses().size(), 3u);
  EXPECT_EQ(path.poses().front().stamp, 2.0);
  EXPECT_EQ(CorrectedPath(0).maxPoses(), 1u);
  path.clear();
  EXPECT_TRUE(path.poses().empty());
}
