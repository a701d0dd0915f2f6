#include "kinect_vo/tum_dataset.h"

#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

namespace kinect_vo {
namespace {

bool fileExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace

std::string readDatasetInfo(const std::string& path, DatasetInfo& info) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    return "cannot read '" + path + "': " + e.what();
  }
  if (!root.IsMap()) return "'" + path + "' is not a YAML map";
  try {
    DatasetInfo result;
    if (root["name"]) result.name = root["name"].as<std::string>();
    for (const char* key : {"fx", "fy", "cx", "cy"})
      if (!root[key]) return "'" + path + "' lacks '" + key + "'";
    result.camera.fx = root["fx"].as<double>();
    result.camera.fy = root["fy"].as<double>();
    result.camera.cx = root["cx"].as<double>();
    result.camera.cy = root["cy"].as<double>();
    if (root["width"]) result.camera.width = root["width"].as<int>();
    if (root["height"]) result.camera.height = root["height"].as<int>();
    if (root["distortion"]) {
      const YAML::Node d = root["distortion"];
      if (!d.IsSequence() || d.size() > 5) return "'" + path + "': distortion must be a list of up to 5 numbers";
      for (std::size_t i = 0; i < d.size(); ++i) result.camera.distortion[i] = d[i].as<double>();
    }
    if (root["depth_scale"]) result.depth.depth_scale = root["depth_scale"].as<double>();
    if (root["depth_invalid"]) {
      const YAML::Node inv = root["depth_invalid"];
      result.depth.invalid_values.clear();
      if (inv.IsSequence())
        for (const auto& v : inv) result.depth.invalid_values.push_back(v.as<int>());
      else
        result.depth.invalid_values.push_back(inv.as<int>());
    }
    if (root["depth_registered_to_rgb"]) result.depth_registered_to_rgb = root["depth_registered_to_rgb"].as<bool>();
    if (root["groundtruth"]) result.groundtruth = root["groundtruth"].as<std::string>();
    if (root["depth_to_rgb"]) {
      const YAML::Node m = root["depth_to_rgb"];
      result.has_depth_to_rgb = true;
      result.depth_to_rgb.scale = m["scale"] ? m["scale"].as<double>() : 1.0;
      result.depth_to_rgb.shift_u = m["shift_u"] ? m["shift_u"].as<double>() : 0.0;
      result.depth_to_rgb.shift_v = m["shift_v"] ? m["shift_v"].as<double>() : 0.0;
      if (!(result.depth_to_rgb.scale > 0.5 && result.depth_to_rgb.scale < 2.0))
        return "'" + path + "': depth_to_rgb/scale must be within 0.5..2";
    }
    const std::string camera_error = result.camera.validate();
    if (!camera_error.empty()) return "'" + path + "': " + camera_error;
    if (!(result.depth.depth_scale > 0.0)) return "'" + path + "': depth_scale must be positive";
    info = result;
  } catch (const YAML::Exception& e) {
    return "'" + path + "': " + e.what();
  }
  return {};
}

std::string TumDataset::open(const std::string& dir, RegistrationMode mode) {
  dir_ = dir;
  entries_.clear();
  skipped_lines_ = 0;
  registrar_ = DepthRegistrar();
  registration_note_.clear();
  const std::string error = readDatasetInfo(dir + "/dataset.yaml", info_);
  if (!error.empty()) return error;
  std::ifstream in(dir + "/associations.txt");
  if (!in) return "cannot open '" + dir + "/associations.txt'";
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    DatasetEntry e;
    if (!(fields >> e.rgb_stamp >> e.rgb_file >> e.depth_stamp >> e.depth_file)) {
      ++skipped_lines_;
      continue;
    }
    entries_.push_back(e);
  }
  if (entries_.empty()) return "'" + dir + "/associations.txt' lists no frames";
  colour_camera_ = info_.camera;
  if (info_.depth_registered_to_rgb) return {};
  if (mode == RegistrationMode::kOff) {
    registration_note_ = "depth is not registered to colour; treated as registered (registration off)";
    return {};
  }
  DepthToColourMapping mapping = info_.depth_to_rgb;
  mapping.centre_u = info_.camera.cx;
  mapping.centre_v = info_.camera.cy;
  if (info_.has_depth_to_rgb) {
    registration_note_ = "depth registered to colour with dataset.yaml's depth_to_rgb";
  } else {
    // Up to 20 frames spread over the sequence: enough outlines at several distances.
    std::vector<RegistrationSample> samples;
    const std::size_t count = std::min<std::size_t>(20, entries_.size());
    for (std::size_t k = 0; k < count; ++k) {
      RgbdFrame f;
      if (!loadRaw(k * entries_.size() / count, f).empty()) continue;
      samples.push_back({f.bgr, f.depth});
    }
    RegistrationEstimate estimate;
    const std::string error = estimateDepthToColour(samples, info_.camera.cx, info_.camera.cy, estimate);
    if (!error.empty()) {
      registration_note_ = "depth is not registered to colour and the registration could not be estimated (" +
                           error + "); treated as registered";
      return {};
    }
    const double centre_u = mapping.centre_u, centre_v = mapping.centre_v;
    mapping = estimate.mapping;
    mapping.centre_u = centre_u;
    mapping.centre_v = centre_v;
    registration_note_ = "depth registered to colour by a mapping estimated from " + std::to_string(samples.size()) +
                         " frames: scale " + std::to_string(mapping.scale) + ", shift " +
                         std::to_string(mapping.shift_u) + ", " + std::to_string(mapping.shift_v) +
                         " px (depth edges to colour edges " + std::to_string(estimate.edge_distance_identity) +
                         " -> " + std::to_string(estimate.edge_distance) + " px)";
  }
  registrar_.configure(mapping, cv::Size(info_.camera.width, info_.camera.height));
  colour_camera_.fx = info_.camera.fx / mapping.scale;
  colour_camera_.fy = info_.camera.fy / mapping.scale;
  return {};
}

std::string TumDataset::load(std::size_t index, RgbdFrame& frame) const {
  const std::string error = loadRaw(index, frame);
  if (!error.empty() || !registrar_.configured()) return error;
  if (frame.depth.size() != registrar_.mapping_size()) return "depth size differs from dataset.yaml's";
  cv::Mat registered;
  registrar_.apply(frame.depth, registered);
  frame.depth = registered;
  frame.camera = colour_camera_;
  return {};
}

std::string TumDataset::loadRaw(std::size_t index, RgbdFrame& frame) const {
  if (index >= entries_.size()) return "frame index out of range";
  const DatasetEntry& e = entries_[index];
  frame.stamp = e.rgb_stamp;
  frame.camera = info_.camera;
  const std::string rgb_path = dir_ + "/" + e.rgb_file, depth_path = dir_ + "/" + e.depth_file;
  if (!fileExists(rgb_path)) return "missing colour file " + e.rgb_file;
  if (!fileExists(depth_path)) return "missing depth file " + e.depth_file;
  frame.bgr = cv::imread(rgb_path, cv::IMREAD_COLOR);
  if (frame.bgr.empty()) return "cannot decode colour file " + e.rgb_file + " (unreadable or truncated)";
  const cv::Mat raw = cv::imread(depth_path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (raw.empty()) return "cannot decode depth file " + e.depth_file + " (unreadable or truncated)";
  const std::string error = convertDepthToMetres(raw, info_.depth, frame.depth);
  if (!error.empty()) return e.depth_file + ": " + error;
  return {};
}

}  // namespace kinect_vo
