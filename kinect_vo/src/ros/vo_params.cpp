#include "kinect_vo/ros/vo_params.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace kinect_vo {
namespace {

template <typename T>
void override(const ros::NodeHandle& pnh, const std::string& name, T& value) {
  pnh.getParam(name, value);
}

void override(const ros::NodeHandle& pnh, const std::string& name, std::uint32_t& value) {
  int v = 0;
  if (pnh.getParam(name, v)) value = static_cast<std::uint32_t>(v);
}

}  // namespace

std::string makeDirectories(const std::string& path) {
  if (path.empty()) return "empty directory name";
  std::string partial;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    partial = path.substr(0, end);
    if (!partial.empty() && ::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
      return "cannot create '" + partial + "': " + std::strerror(errno);
    start = end + 1;
  }
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return "'" + path + "' is not a directory";
  return {};
}

const char* claheModeName(ClaheMode mode) {
  switch (mode) {
    case ClaheMode::kOff: return "off";
    case ClaheMode::kOn: return "on";
    case ClaheMode::kAuto: return "auto";
  }
  return "on";
}

std::string readVoConfig(const ros::NodeHandle& pnh, VoConfig& config) {
  std::string source = "default";
  pnh.getParam("config", source);
  VoConfig c;
  if (source.find('/') != std::string::npos || source.find(".yaml") != std::string::npos) {
    const std::string error = loadVoConfig(source, c);
    if (!error.empty()) return error;
  } else if (!VoConfig::byName(source, c)) {
    return "unknown configuration '" + source + "' (default, thesis, or a YAML file path)";
  }
  override(pnh, "mask/min_depth", c.mask.min_depth);
  override(pnh, "mask/max_depth", c.mask.max_depth);
  std::string clahe;
  if (pnh.getParam("contrast/clahe", clahe)) {
    if (clahe == "off") c.contrast.mode = ClaheMode::kOff;
    else if (clahe == "on") c.contrast.mode = ClaheMode::kOn;
    else if (clahe == "auto") c.contrast.mode = ClaheMode::kAuto;
    else return "contrast/clahe must be off, on or auto, not '" + clahe + "'";
  }
  override(pnh, "contrast/clip_limit", c.contrast.clip_limit);
  override(pnh, "features/max_features", c.features.max_features);
  override(pnh, "features/orb_fast_threshold", c.features.orb_fast_threshold);
  override(pnh, "features/balance_cells", c.features.balance_cells);
  override(pnh, "matching/max_distance", c.matching.max_distance);
  override(pnh, "ransac/inlier_threshold", c.ransac.inlier_threshold);
  override(pnh, "ransac/min_iterations", c.ransac.min_iterations);
  override(pnh, "ransac/max_iterations", c.ransac.max_iterations);
  override(pnh, "ransac/min_inliers", c.ransac.min_inliers);
  override(pnh, "ransac/seed", c.ransac.seed);
  override(pnh, "gate/enabled", c.gate.enabled);
  override(pnh, "gate/translation", c.gate.translation);
  override(pnh, "gate/rotation_deg", c.gate.rotation_deg);
  override(pnh, "planar/enabled", c.planar.enabled);
  override(pnh, "planar/camera_height", c.planar.camera_height);
  override(pnh, "planar/camera_pitch_deg", c.planar.camera_pitch_deg);
  const std::string invalid = c.validate();
  if (!invalid.empty()) return invalid;
  config = c;
  return {};
}

}  // namespace kinect_vo
