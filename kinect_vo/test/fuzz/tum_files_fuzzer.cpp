// libFuzzer target: the TUM dataset files a user or a download hands the offline runner and the DatasetPlayer:
// dataset.yaml (parseDatasetInfo), associations.txt (parseAssociations) and odometry.txt (parseBaseOdometry);
// the first byte picks the file, the rest is its text. Invariants: nothing throws; an accepted dataset.yaml
// gives a camera that validates and a positive finite depth scale, and formatDatasetInfo writes it so that it
// reads back to the same numbers; every accepted association has stamps that ros::Time can hold and image
// paths that are relative without '..'; accepted odometry is finite and in stamp order.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "fuzz_input.h"
#include "kinect_vo/tum_dataset.h"

namespace {

// A violated invariant is a finding: say which one, then abort so libFuzzer keeps the input.
#define check(condition)                                                                \
  do {                                                                                  \
    if (!(condition)) {                                                                 \
      std::fprintf(stderr, "invariant violated: %s (line %d)\n", #condition, __LINE__); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

bool stampOk(double t) { return std::isfinite(t) && t >= 0.0 && t <= kinect_vo::kMaxDatasetStamp; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  kinect_vo::fuzz::FuzzInput in(data, size);
  const uint8_t which = in.take<uint8_t>() % 3;
  const std::string text = in.text(in.remaining());
  std::string problem;
  if (which == 0) {
    kinect_vo::DatasetInfo info;
    if (kinect_vo::parseDatasetInfo(text, "dataset.yaml", info).empty()) {
      check(info.camera.validate().empty());
      check(info.depth.depth_scale > 0.0 && std::isfinite(info.depth.depth_scale));
      for (int v : info.depth.invalid_values) check(v >= 0 && v <= 65535);
      // What the writer makes of an accepted file reads back to the same numbers (names may lose quotes).
      kinect_vo::DatasetInfo back;
      check(kinect_vo::parseDatasetInfo(kinect_vo::formatDatasetInfo(info, 1), "written", back).empty());
      check(back.camera.width == info.camera.width && back.camera.height == info.camera.height);
      check(back.camera.fx == info.camera.fx && back.camera.fy == info.camera.fy);
      check(back.camera.cx == info.camera.cx && back.camera.cy == info.camera.cy);
      check(back.camera.distortion == info.camera.distortion);
      check(back.depth.depth_scale == info.depth.depth_scale && back.depth.invalid_values == info.depth.invalid_values);
      check(back.depth_registered_to_rgb == info.depth_registered_to_rgb &&
            back.has_depth_to_rgb == info.has_depth_to_rgb);
      if (info.has_depth_to_rgb)
        check(back.depth_to_rgb.scale == info.depth_to_rgb.scale &&
              back.depth_to_rgb.shift_u == info.depth_to_rgb.shift_u &&
              back.depth_to_rgb.shift_v == info.depth_to_rgb.shift_v);
    }
  } else if (which == 1) {
    std::istringstream stream(text);
    std::vector<kinect_vo::DatasetEntry> entries;
    const int skipped = kinect_vo::parseAssociations(stream, entries, problem);
    check(skipped >= 0 && (skipped == 0) == problem.empty());
    for (const kinect_vo::DatasetEntry& e : entries) {
      check(stampOk(e.rgb_stamp) && stampOk(e.depth_stamp));
      check(kinect_vo::isSafeRelativePath(e.rgb_file) && kinect_vo::isSafeRelativePath(e.depth_file));
      check(e.rgb_file.find("..") == std::string::npos || e.rgb_file.find("/../") == std::string::npos);
    }
  } else {
    std::istringstream stream(text);
    std::vector<kinect_vo::BaseOdometry> poses;
    kinect_vo::parseBaseOdometry(stream, poses, problem);
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const kinect_vo::BaseOdometry& o = poses[i];
      check(stampOk(o.stamp) && std::isfinite(o.x) && std::isfinite(o.y) && std::isfinite(o.theta));
      if (i > 0) check(o.stamp >= poses[i - 1].stamp);
    }
  }
  return 0;
}
