// libFuzzer target: geometry_msgs/Pose (a PoseStamped's pose) and geometry_msgs/Transform (a TF lookup such as
// the camera mount base_footprint -> camera) -> Eigen isometries, then what the estimator does with a mount:
// inverse and composition. Seven raw doubles per message (NaN, infinities, zero and non-unit quaternions occur).
// Invariants: never throws; an accepted isometry is finite with an orthonormal rotation (det 1), its translation
// stays within the accepted range, and mount.inverse() * x * mount stays finite; a refused one leaves the
// output untouched.

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_input.h"
#include "kinect_vo/ros/conversions.h"

namespace {

// A violated invariant is a finding: say which one, then abort so libFuzzer keeps the input.
#define check(condition)                                                                \
  do {                                                                                  \
    if (!(condition)) {                                                                 \
      std::fprintf(stderr, "invariant violated: %s (line %d)\n", #condition, __LINE__); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

void checkIsometry(const Eigen::Isometry3d& t) {
  check(t.matrix().allFinite());
  const Eigen::Matrix3d r = t.linear();
  check((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9);
  check(std::fabs(r.determinant() - 1.0) < 1e-9);
  check(t.translation().cwiseAbs().maxCoeff() <= 1e6);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  kinect_vo::fuzz::FuzzInput in(data, size);
  geometry_msgs::Pose pose;
  pose.position.x = in.take<double>();
  pose.position.y = in.take<double>();
  pose.position.z = in.take<double>();
  pose.orientation.x = in.take<double>();
  pose.orientation.y = in.take<double>();
  pose.orientation.z = in.take<double>();
  pose.orientation.w = in.take<double>();
  geometry_msgs::Transform mount_msg;
  mount_msg.translation.x = in.take<double>();
  mount_msg.translation.y = in.take<double>();
  mount_msg.translation.z = in.take<double>();
  mount_msg.rotation.x = in.take<double>();
  mount_msg.rotation.y = in.take<double>();
  mount_msg.rotation.z = in.take<double>();
  mount_msg.rotation.w = in.take<double>();

  const Eigen::Isometry3d sentinel = Eigen::Translation3d(7.0, 0.0, 0.0) * Eigen::Isometry3d::Identity();
  Eigen::Isometry3d camera = sentinel, mount = sentinel;
  const bool pose_ok = kinect_vo::convert::fromMsg(pose, camera).empty();
  const bool mount_ok = kinect_vo::convert::fromMsg(mount_msg, mount).empty();
  if (pose_ok)
    checkIsometry(camera);
  else
    check(camera.isApprox(sentinel));
  if (mount_ok)
    checkIsometry(mount);
  else
    check(mount.isApprox(sentinel));
  if (pose_ok && mount_ok) {
    // What the estimator nodelet computes from a mount: base poses and the camera motion through the mount.
    check((camera * mount.inverse()).matrix().allFinite());
    check((mount.inverse() * camera * mount).matrix().allFinite());
    geometry_msgs::Pose back;
    check(kinect_vo::convert::toMsg(camera * mount.inverse(), back));
  }
  return 0;
}
