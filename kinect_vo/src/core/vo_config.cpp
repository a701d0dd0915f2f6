#include "kinect_vo/vo_config.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace kinect_vo {

VoConfig VoConfig::thesis() {
  VoConfig c;  // the member defaults are the thesis's numbers
  c.name = "thesis";
  return c;
}

VoConfig VoConfig::defaults() {
  // The thesis's method with the changes that measured better on real Kinect sequences
  // (README.md, "Accuracy", has the figures behind each).
  VoConfig c = thesis();
  c.name = "default";
  // 3 levels (thesis 8): finer keypoints; OpenCV's masked ORB takes 1.9x the CPU with 4 (issue 18), which
  // measured no better on the four folds (3 levels: within 3 % on every fold and metric, better on 7 of 12).
  c.features.orb_levels = 3;
  c.ransac.early_stop = RansacParams::EarlyStop::kAdaptive;  // stop when consensus is typical, not at 1000
  c.ransac.min_iterations = 20;
  c.refine.enabled = true;                                     // noise-weighted reprojection + depth refinement
  c.matching.guided = true;                                    // constant-velocity guided matching
  c.local_model.depth_weighted_fusion = true;                  // near observations weigh more
  c.local_model.keyframes = 6;                                 // anchor the model to nearby keyframes
  c.local_model.cull_stale = true;                        // the map stops growing on revisits
  c.features.undistort_keypoints = true;  // back-project through the lens model: fr1 rotation RPE -11 %
  return c;
}

bool VoConfig::byName(const std::string& name, VoConfig& config) {
  if (name == "thesis") config = thesis();
  else if (name == "default") config = defaults();
  else return false;
  return true;
}

int VoConfig::effectiveMaxDistance() const {
  return matching.max_distance >= 0 ? matching.max_distance : defaultMaxDistance(features.detector);
}

std::string VoConfig::validate() const {
  if (!(mask.min_depth >= 0.0) || !(mask.max_depth > mask.min_depth)) return "mask: need 0 <= min_depth < max_depth";
  if (mask.erode_radius < 0) return "mask: erode_radius must be >= 0";
  if (contrast.clip_limit <= 0.0 || contrast.tile_grid < 1) return "contrast: clip_limit > 0 and tile_grid >= 1";
  if (features.max_features < 1) return "features: max_features must be >= 1";
  if (features.orb_levels < 1 || features.orb_scale <= 1.0) return "features: orb_levels >= 1, orb_scale > 1";
  if (features.balance_cells < 0 || !(features.balance_oversample >= 1.0))
    return "features: balance_cells >= 0 (0 = off), balance_oversample >= 1";
  if (ransac.base_size < 3) return "ransac: base_size must be >= 3 (a rigid fit needs 3 points)";
  if (ransac.min_correspondences < 3) return "ransac: min_correspondences must be >= 3";
  if (!(ransac.inlier_threshold > 0.0)) return "ransac: inlier_threshold must be > 0";
  if (!(ransac.confidence > 0.0 && ransac.confidence < 1.0)) return "ransac: confidence must be in (0, 1)";
  if (ransac.max_iterations < 1 || ransac.min_iterations < 0) return "ransac: max_iterations >= 1, min_iterations >= 0";
  if (refine.iterations < 0 || !(refine.pixel_sigma > 0) || !(refine.depth_sigma_at_1m > 0) || !(refine.huber > 0) ||
      !(refine.inlier_sigmas > 0))
    return "refine: iterations >= 0 and positive sigmas, huber and inlier_sigmas";
  if (local_model.frames < 1 || local_model.stride < 1) return "local_model: frames and stride must be >= 1";
  if (gate.translation < 0.0 || gate.rotation_deg < 0.0) return "gate: thresholds must be >= 0";
  if (!std::isfinite(planar.camera_height) || !(std::abs(planar.camera_pitch_deg) < 90.0))
    return "planar: camera_height must be finite and |camera_pitch_deg| < 90";
  return {};
}

namespace {

// Reads `key` of `node` into `value` if present; records the key as known.
template <typename T>
void read(const YAML::Node& node, const char* key, T& value, std::set<std::string>& known) {
  known.insert(key);
  if (node[key]) value = node[key].as<T>();
}

std::string checkKnown(const YAML::Node& node, const std::string& section, const std::set<std::string>& known) {
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (!known.count(key)) return "unknown key '" + (section.empty() ? key : section + "/" + key) + "'";
  }
  return {};
}

std::string claheModeName(ClaheMode mode) {
  switch (mode) {
    case ClaheMode::kOff: return "off";
    case ClaheMode::kOn: return "on";
    case ClaheMode::kAuto: return "auto";
  }
  return "on";
}

bool parseClaheMode(const std::string& name, ClaheMode& mode) {
  if (name == "off" || name == "false") mode = ClaheMode::kOff;
  else if (name == "on" || name == "true") mode = ClaheMode::kOn;
  else if (name == "auto") mode = ClaheMode::kAuto;
  else return false;
  return true;
}

std::string applySections(const YAML::Node& root, VoConfig& c) {
  std::set<std::string> top{"base", "name"};
  std::string error;
  auto section = [&](const char* name, auto&& body) {
    top.insert(name);
    const YAML::Node node = root[name];
    if (!node || !error.empty()) return;
    if (!node.IsMap()) {
      error = std::string(name) + " must be a map";
      return;
    }
    std::set<std::string> known;
    body(node, known);
    if (error.empty()) error = checkKnown(node, name, known);
  };
  section("mask", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "min_depth", c.mask.min_depth, k);
    read(n, "max_depth", c.mask.max_depth, k);
    read(n, "erode_radius", c.mask.erode_radius, k);
  });
  section("contrast", [&](const YAML::Node& n, std::set<std::string>& k) {
    std::string mode = claheModeName(c.contrast.mode);
    read(n, "clahe", mode, k);
    if (!parseClaheMode(mode, c.contrast.mode)) error = "contrast/clahe must be off, on or auto";
    read(n, "clip_limit", c.contrast.clip_limit, k);
    read(n, "tile_grid", c.contrast.tile_grid, k);
    read(n, "auto_min_features", c.contrast.auto_min_features, k);
  });
  section("features", [&](const YAML::Node& n, std::set<std::string>& k) {
    std::string detector = toString(c.features.detector);
    read(n, "detector", detector, k);
    if (!parseDetectorType(detector, c.features.detector)) error = "features/detector must be orb, akaze or brisk";
    read(n, "max_features", c.features.max_features, k);
    read(n, "orb_levels", c.features.orb_levels, k);
    read(n, "orb_scale", c.features.orb_scale, k);
    read(n, "orb_fast_threshold", c.features.orb_fast_threshold, k);
    read(n, "undistort_keypoints", c.features.undistort_keypoints, k);
    read(n, "balance_cells", c.features.balance_cells, k);
    read(n, "balance_oversample", c.features.balance_oversample, k);
  });
  section("matching", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "max_distance", c.matching.max_distance, k);
    read(n, "guided", c.matching.guided, k);
    read(n, "guided_radius", c.matching.guided_radius, k);
    read(n, "guided_min_matches", c.matching.guided_min_matches, k);
  });
  section("ransac", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "base_size", c.ransac.base_size, k);
    read(n, "inlier_threshold", c.ransac.inlier_threshold, k);
    read(n, "min_iterations", c.ransac.min_iterations, k);
    read(n, "max_iterations", c.ransac.max_iterations, k);
    read(n, "min_correspondences", c.ransac.min_correspondences, k);
    read(n, "min_inliers", c.ransac.min_inliers, k);
    read(n, "seed", c.ransac.seed, k);
    std::string stop = c.ransac.early_stop == RansacParams::EarlyStop::kAdaptive ? "adaptive" : "running_mean";
    read(n, "early_stop", stop, k);
    if (stop == "adaptive") c.ransac.early_stop = RansacParams::EarlyStop::kAdaptive;
    else if (stop == "running_mean") c.ransac.early_stop = RansacParams::EarlyStop::kRunningMean;
    else error = "ransac/early_stop must be running_mean or adaptive";
    read(n, "confidence", c.ransac.confidence, k);
  });
  section("refine", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "enabled", c.refine.enabled, k);
    read(n, "iterations", c.refine.iterations, k);
    read(n, "pixel_sigma", c.refine.pixel_sigma, k);
    read(n, "depth_sigma_at_1m", c.refine.depth_sigma_at_1m, k);
    read(n, "huber", c.refine.huber, k);
    read(n, "inlier_sigmas", c.refine.inlier_sigmas, k);
  });
  section("local_model", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "frames", c.local_model.frames, k);
    read(n, "stride", c.local_model.stride, k);
    read(n, "depth_weighted_fusion", c.local_model.depth_weighted_fusion, k);
    read(n, "keyframes", c.local_model.keyframes, k);
    read(n, "keyframe_angle_deg", c.local_model.keyframe_angle_deg, k);
    read(n, "keyframe_distance", c.local_model.keyframe_distance, k);
    read(n, "cull_stale", c.local_model.cull_stale, k);
  });
  section("gate", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "enabled", c.gate.enabled, k);
    read(n, "translation", c.gate.translation, k);
    read(n, "rotation_deg", c.gate.rotation_deg, k);
  });
  section("planar", [&](const YAML::Node& n, std::set<std::string>& k) {
    read(n, "enabled", c.planar.enabled, k);
    read(n, "camera_height", c.planar.camera_height, k);
    read(n, "camera_pitch_deg", c.planar.camera_pitch_deg, k);
  });
  if (!error.empty()) return error;
  return checkKnown(root, "", top);
}

}  // namespace

std::string loadVoConfig(const std::string& path, VoConfig& config) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    return "cannot read config '" + path + "': " + e.what();
  }
  if (root.IsNull()) return {};  // an empty file changes nothing
  if (!root.IsMap()) return "config '" + path + "' must be a YAML map";
  VoConfig result = config;
  try {
    if (root["base"] && !VoConfig::byName(root["base"].as<std::string>(), result))
      return "unknown base configuration '" + root["base"].as<std::string>() + "' (thesis, default)";
    const std::string error = applySections(root, result);
    if (!error.empty()) return "config '" + path + "': " + error;
    if (root["name"]) result.name = root["name"].as<std::string>();
  } catch (const YAML::Exception& e) {
    return "config '" + path + "': " + e.what();
  }
  const std::string invalid = result.validate();
  if (!invalid.empty()) return "config '" + path + "': " + invalid;
  config = result;
  return {};
}

std::string toYaml(const VoConfig& c) {
  std::ostringstream out;
  out << "name: " << c.name << "\n"
      << "mask: {min_depth: " << c.mask.min_depth << ", max_depth: " << c.mask.max_depth
      << ", erode_radius: " << c.mask.erode_radius << "}\n"
      << "contrast: {clahe: " << claheModeName(c.contrast.mode) << ", clip_limit: " << c.contrast.clip_limit
      << ", tile_grid: " << c.contrast.tile_grid << ", auto_min_features: " << c.contrast.auto_min_features << "}\n"
      << "features: {detector: " << toString(c.features.detector) << ", max_features: " << c.features.max_features
      << ", orb_levels: " << c.features.orb_levels << ", orb_scale: " << c.features.orb_scale
      << ", orb_fast_threshold: " << c.features.orb_fast_threshold
      << ", undistort_keypoints: " << (c.features.undistort_keypoints ? "true" : "false")
      << ", balance_cells: " << c.features.balance_cells << ", balance_oversample: " << c.features.balance_oversample
      << "}\n"
      << "matching: {max_distance: " << c.matching.max_distance << ", guided: " << (c.matching.guided ? "true" : "false")
      << ", guided_radius: " << c.matching.guided_radius << ", guided_min_matches: " << c.matching.guided_min_matches
      << "}\n"
      << "ransac: {base_size: " << c.ransac.base_size << ", inlier_threshold: " << c.ransac.inlier_threshold
      << ", min_iterations: " << c.ransac.min_iterations << ", max_iterations: " << c.ransac.max_iterations
      << ", min_correspondences: " << c.ransac.min_correspondences << ", min_inliers: " << c.ransac.min_inliers
      << ", seed: " << c.ransac.seed << ", early_stop: "
      << (c.ransac.early_stop == RansacParams::EarlyStop::kAdaptive ? "adaptive" : "running_mean")
      << ", confidence: " << c.ransac.confidence << "}\n"
      << "refine: {enabled: " << (c.refine.enabled ? "true" : "false") << ", iterations: " << c.refine.iterations
      << ", pixel_sigma: " << c.refine.pixel_sigma << ", depth_sigma_at_1m: " << c.refine.depth_sigma_at_1m
      << ", huber: " << c.refine.huber << ", inlier_sigmas: " << c.refine.inlier_sigmas << "}\n"
      << "local_model: {frames: " << c.local_model.frames << ", stride: " << c.local_model.stride
      << ", depth_weighted_fusion: " << (c.local_model.depth_weighted_fusion ? "true" : "false")
      << ", keyframes: " << c.local_model.keyframes << ", keyframe_angle_deg: " << c.local_model.keyframe_angle_deg
      << ", keyframe_distance: " << c.local_model.keyframe_distance
      << ", cull_stale: " << (c.local_model.cull_stale ? "true" : "false") << "}\n"
      << "gate: {enabled: " << (c.gate.enabled ? "true" : "false") << ", translation: " << c.gate.translation
      << ", rotation_deg: " << c.gate.rotation_deg << "}\n"
      << "planar: {enabled: " << (c.planar.enabled ? "true" : "false") << ", camera_height: " << c.planar.camera_height
      << ", camera_pitch_deg: " << c.planar.camera_pitch_deg << "}\n";
  return out.str();
}

}  // namespace kinect_vo
