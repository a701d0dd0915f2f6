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
    const std::string camera_error = result.camera.validate();
    if (!camera_error.empty()) return "'" + path + "': " + camera_error;
    if (!(result.depth.depth_scale > 0.0)) return "'" + path + "': depth_scale must be positive";
    info = result;
  } catch (const YAML::Exception& e) {
    return "'" + path + "': " + e.what();
  }
  return {};
}

std::string TumDataset::open(const std::string& dir) {
  dir_ = dir;
  entries_.clear();
  skipped_lines_ = 0;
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
  return {};
}

std::string TumDataset::load(std::size_t index, RgbdFrame& frame) const {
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
