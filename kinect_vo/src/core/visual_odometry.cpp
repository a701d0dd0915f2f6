#include "kinect_vo/visual_odometry.h"

#include "stopwatch.h"

namespace kinect_vo {

VisualOdometry::VisualOdometry(const VoConfig& config) : frontend_(config), estimator_(config) {}

FrameResult VisualOdometry::process(const RgbdFrame& frame, const Eigen::Isometry3d* motion_prior) {
  Stopwatch watch;
  frontend_.process(frame, frame_);
  FrameResult result = estimator_.estimate(frame_, motion_prior);
  result.total_ms = watch.lap();
  return result;
}

}  // namespace kinect_vo
