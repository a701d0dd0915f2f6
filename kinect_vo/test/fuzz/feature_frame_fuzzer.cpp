// libFuzzer target: kinect_vo_msgs/FeatureFrame -> FrameFeatures (the estimator's input from any peer), then
// the estimator itself on what was accepted. Counts, camera, keypoints, points (raw floats: NaN, zero and
// negative depth occur) and descriptor bytes come from the input. Invariants: fromMsg never throws, an accepted
// frame has consistent arrays and points with positive finite depth, and the estimator given two accepted frames
// neither throws nor returns a non-finite pose.

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_input.h"
#include "kinect_vo/pose_estimator.h"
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

void fill(kinect_vo::fuzz::FuzzInput& in, kinect_vo_msgs::FeatureFrame& msg) {
  const uint8_t flags = in.take<uint8_t>();
  // A valid camera most of the time, so the per-feature checks are reached; raw values otherwise.
  if (flags & 1) {
    msg.width = in.take<uint32_t>();
    msg.height = in.take<uint32_t>();
    msg.fx = in.take<double>();
    msg.fy = in.take<double>();
    msg.cx = in.take<double>();
    msg.cy = in.take<double>();
  } else {
    msg.width = 640;
    msg.height = 480;
    msg.fx = msg.fy = 525.0;
    msg.cx = 319.5;
    msg.cy = 239.5;
  }
  std::size_t n = in.take<uint8_t>();
  msg.keypoints.resize(n);
  msg.points.resize((flags & 2) ? in.take<uint8_t>() : n);
  for (auto& k : msg.keypoints) {
    k.x = in.take<float>();
    k.y = in.take<float>();
    k.size = 31.0f;
    k.octave = in.take<int8_t>();
  }
  for (auto& p : msg.points) {
    if (flags & 4) {
      p.x = in.take<float>();
      p.y = in.take<float>();
      p.z = in.take<float>();
    } else {
      // Plausible points, so two frames can share enough matches to reach RANSAC and the refiner.
      p.x = static_cast<int8_t>(in.take<uint8_t>()) / 64.0f;
      p.y = static_cast<int8_t>(in.take<uint8_t>()) / 64.0f;
      p.z = in.take<uint8_t>() / 32.0f;
    }
  }
  msg.descriptor_rows = (flags & 8) ? in.take<uint32_t>() : static_cast<uint32_t>(n);
  msg.descriptor_cols = (flags & 16) ? in.take<uint32_t>() : 32u;
  const uint64_t bytes = static_cast<uint64_t>(msg.descriptor_rows) * msg.descriptor_cols;
  msg.descriptors = in.bytes(std::min<uint64_t>(bytes, 65536));
  msg.descriptors.resize(std::min<uint64_t>(bytes, 65536));
  msg.header.stamp = ros::Time(in.take<uint16_t>());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  kinect_vo::fuzz::FuzzInput in(data, size);
  kinect_vo::PoseEstimator estimator(kinect_vo::VoConfig::defaults());
  for (int frame = 0; frame < 2; ++frame) {
    kinect_vo_msgs::FeatureFrame msg;
    fill(in, msg);
    kinect_vo::FrameFeatures features;
    const std::string error = kinect_vo::convert::fromMsg(msg, features);
    if (!error.empty()) continue;
    const kinect_vo::FeatureSet& f = features.features;
    check(f.points.size() == f.keypoints.size());
    check(f.size() == 0 || f.descriptors.rows == static_cast<int>(f.size()));
    for (const Eigen::Vector3f& p : f.points) check(p.allFinite() && p.z() > 0.0f);
    // A frame without features needs no camera (a rejected frame carries only its reason).
    check(f.size() == 0 || features.camera.validate().empty());
    const kinect_vo::FrameResult result = estimator.estimate(features);
    check(result.world_T_camera.matrix().allFinite());
  }
  return 0;
}
