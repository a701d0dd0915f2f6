// libFuzzer target: the landmark map reader (a PCD and its .desc) through kinect_vo::parseLandmarks, what
// loadLandmarks runs on the two files. The first two bytes (little-endian) give the PCD's length; the PCD
// follows, the rest is the .desc. Invariants (abort on violation): a refused pair leaves the output as it
// was; an accepted one has one position, one observation count and one descriptor row per landmark,
// finite positions and counts >= 0.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "kinect_vo/landmark_io.h"

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t pcd_size = std::min<std::size_t>(size - 2, std::size_t(data[0]) | (std::size_t(data[1]) << 8));
  const std::string pcd(reinterpret_cast<const char*>(data) + 2, pcd_size);
  const std::string desc(reinterpret_cast<const char*>(data) + 2 + pcd_size, size - 2 - pcd_size);

  kinect_vo::SavedLandmarks out;
  out.positions.assign(1, Eigen::Vector3f(1, 2, 3));  // a marker: refused input must leave it
  out.observations.assign(1, 42);
  const std::string why = kinect_vo::parseLandmarks(pcd, desc, "fuzz.pcd", out);
  if (!why.empty()) {
    require(out.positions.size() == 1 && out.observations.size() == 1 && out.observations[0] == 42);
    return 0;
  }
  const std::size_t n = out.positions.size();
  require(out.observations.size() == n);
  require(n == 0 ? out.descriptors.empty() : std::size_t(out.descriptors.rows) == n);
  require(n == 0 || (out.descriptors.type() == CV_8UC1 && out.descriptors.cols > 0 && out.descriptors.isContinuous()));
  for (std::size_t i = 0; i < n; ++i) {
    require(out.positions[i].allFinite());
    require(out.observations[i] >= 0);
  }
  return 0;
}
