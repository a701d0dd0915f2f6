// libFuzzer target: sensor_msgs/CameraInfo -> CameraModel. Size, K, D and the distortion model come from the
// input (K and D as raw doubles, so NaN, infinities, zero and absurd focal lengths occur). Invariants: never
// throws; an accepted model passes CameraModel::validate(), is finite, and back-projects a pixel to a finite
// point; a refused one leaves the output untouched.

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

const char* const kModels[] = {"plumb_bob", "rational_polynomial", "equidistant", ""};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  kinect_vo::fuzz::FuzzInput in(data, size);
  sensor_msgs::CameraInfo info;
  info.width = in.take<uint32_t>();
  info.height = in.take<uint32_t>();
  info.distortion_model = kModels[in.take<uint8_t>() % 4];
  for (double& k : info.K) k = in.take<double>();
  info.D.resize(in.take<uint8_t>() % 16);
  for (double& d : info.D) d = in.take<double>();
  kinect_vo::CameraModel camera;
  camera.fx = 123.0;
  const std::string error = kinect_vo::convert::cameraInfoToModel(info, camera);
  if (!error.empty()) {
    check(camera.fx == 123.0);
    return 0;
  }
  check(camera.validate().empty());
  check(std::isfinite(camera.fx) && std::isfinite(camera.fy) && std::isfinite(camera.cx) && std::isfinite(camera.cy));
  const Eigen::Vector3f p = camera.backProject(static_cast<float>(camera.width - 1), 0.0f, 1.0f);
  check(p.allFinite());
  const Eigen::Vector2d u = camera.undistortPixel(camera.width * 0.5, camera.height * 0.5);
  check(u.allFinite());
  return 0;
}
