#include "kinect_vo/vo_config.h"

#include <algorithm>
#include <cstdint>

#include <yaml-cpp/yaml.h>

#include "kinect_vo/vo_schema.h"

namespace kinect_vo {

VoConfig VoConfig::thesis() {
  VoConfig c;  // the member defaults are the thesis's numbers
  c.name = "thesis";
  return c;
}

VoConfig VoConfig::defaults() {
  // The thesis's method with the changes that measured better on real Kinect sequences
  // (docs/accuracy_and_speed.md has the figures behind each).
  VoConfig c = thesis();
  c.name = "default";
  // 4 levels (thesis 8): finer keypoints, half the ORB time. 3 levels cost 25 % less ORB time and stayed within
  // 3 % on the four folds, but over the whole of fr1/rpy ATE rose 6 % (0.0254 -> 0.0269 m, 5 seeds): not taken.
  c.features.orb_levels = 4;
  c.ransac.early_stop = RansacParams::EarlyStop::kAdaptive;  // stop when consensus is typical, not at 1000
  c.ransac.min_iterations = 20;
  c.refine.enabled = true;                     // noise-weighted reprojection + depth refinement
  c.matching.guided = true;                    // constant-velocity guided matching
  c.local_model.depth_weighted_fusion = true;  // near observations weigh more
  c.local_model.keyframes = 6;                 // anchor the model to nearby keyframes
  c.local_model.cull_stale = true;             // the map stops growing on revisits
  // Keyframes near the predicted pose only: with keyframes from anywhere, the simulated aliasing case (two
  // identical rooms 5.12 m apart, test/sim) matched the other room after a dropout and jumped into it.
  c.local_model.keyframe_radius = 2.0;
  c.features.undistort_keypoints = true;  // back-project through the lens model: fr1 rotation RPE -11 %
  // The back-end (issue 15; kinect_vo/scripts/benchmark_backend.py has the figures): loops between keyframes 3 s
  // apart or more, a keyframe every 10 deg (fr1/rpy turns ~50 deg/s), verification that takes 20 inliers with a
  // looser match filter (ORB views of one place after a roll keep fewer strict matches), and only near revisits
  // (loop_max_baseline: wide-baseline loops made 7scenes_redkitchen_a worse). 5 seeds, --sequential, off -> on:
  // fr1/rpy ATE 0.0255 -> 0.0210 m, RPE 0.0424 -> 0.0393 m/s and 2.215 -> 2.124 deg/s (16 loops accepted);
  // redkitchen unchanged at 0.0259 m / 0.0272 m/s / 1.253 deg/s (no loop accepted: no revisit there).
  c.backend.enabled = true;
  c.backend.loop_min_age_s = 3.0;
  c.backend.keyframe_angle_deg = 10.0;
  c.backend.verify.min_inliers = 20;
  c.backend.verify.min_inlier_ratio = 0.2;
  c.backend.verify.ratio = 0.9;
  c.backend.verify.max_distance = 64;
  return c;
}

bool VoConfig::byName(const std::string& name, VoConfig& config) {
  if (name == "thesis")
    config = thesis();
  else if (name == "default")
    config = defaults();
  else
    return false;
  return true;
}

int VoConfig::effectiveMaxDistance() const {
  return matching.max_distance >= 0 ? matching.max_distance : defaultMaxDistance(features.detector);
}

std::string VoConfig::validate() const {
  // Each key's own range is in the schema; what remains are the rules between keys.
  for (const VoKey& key : voSchema()) {
    const std::string error = key.checkRange(*this);
    if (!error.empty()) return error;
  }
  if (!(mask.max_depth > mask.min_depth)) return "mask: need min_depth < max_depth";
  if (ransac.min_iterations > ransac.max_iterations) return "ransac: need min_iterations <= max_iterations";
  return {};
}

const char* claheModeName(ClaheMode mode) {
  switch (mode) {
    case ClaheMode::kOff:
      return "off";
    case ClaheMode::kOn:
      return "on";
    case ClaheMode::kAuto:
      return "auto";
  }
  return "on";
}

bool parseClaheMode(const std::string& name, ClaheMode& mode) {
  VoConfig c;
  if (!findVoKey("contrast", "clahe")->set(c, VoValue(name)).empty()) return false;
  mode = c.contrast.mode;
  return true;
}

namespace {

// A YAML scalar as a value of `key`'s type (yaml-cpp throws on anything else: another type, a map, nothing).
VoValue yamlValue(const YAML::Node& node, const VoKey& key) {
  switch (key.type) {
    case VoType::kBool:
      return VoValue(node.as<bool>());
    case VoType::kInt:
      return VoValue(node.as<std::int64_t>());
    case VoType::kReal:
      return VoValue(node.as<double>());
    case VoType::kChoice:
      break;
  }
  // A free-text key left empty (`vocabulary_file:`) reads as YAML's null: the empty string.
  if (key.choices.empty() && node.IsNull()) return VoValue(std::string());
  return VoValue(node.as<std::string>());
}

// A value as YAML text: free text (a file name) double-quoted, so an empty one or one with YAML's special
// characters reads back as the same string.
std::string yamlText(const VoKey& key, const VoValue& value) {
  if (key.type != VoType::kChoice || !key.choices.empty()) return formatVoValue(value);
  std::string quoted = "\"";
  for (char ch : std::get<std::string>(value)) {
    if (ch == '"' || ch == '\\') quoted += '\\';
    quoted += ch;
  }
  return quoted + "\"";
}

std::string applySections(const YAML::Node& root, VoConfig& c) {
  for (const auto& item : root) {
    const std::string section = item.first.as<std::string>();
    if (section == "base" || section == "name") continue;
    const auto& sections = voSections();
    if (std::find(sections.begin(), sections.end(), section) == sections.end()) return "unknown key '" + section + "'";
    if (!item.second.IsMap()) return section + " must be a map";
    for (const auto& entry : item.second) {
      const std::string name = entry.first.as<std::string>();
      const VoKey* key = findVoKey(section, name);
      if (!key) return "unknown key '" + section + "/" + name + "'";
      const std::string error = key->set(c, yamlValue(entry.second, *key));
      if (!error.empty()) return error;
    }
  }
  return {};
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
  std::string out =
      "# kinect_vo configuration \"" + c.name +
      "\", every key of every section (the schema in\n"
      "# include/kinect_vo/vo_schema.h). kinect_vo_offline --config and the nodelets' config parameter read it; a\n"
      "# file may also give only some keys, over the named configuration of a `base: default` or `base: thesis` line.\n"
      "name: " +
      c.name + "\n";
  std::string section;
  for (const VoKey& key : voSchema()) {
    if (key.section != section) out += (section = key.section) + ":\n";
    out += documentedLine("  " + key.name + ": " + yamlText(key, key.get(c)), key, false, "");
  }
  return out;
}

}  // namespace kinect_vo
