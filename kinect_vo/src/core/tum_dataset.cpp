#include "kinect_vo/tum_dataset.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include <octomap_sink/SafeFiles.h>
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
  std::ifstream in(path);
  if (!in) return "cannot read '" + path + "'";
  std::ostringstream text;
  text << in.rdbuf();
  return parseDatasetInfo(text.str(), path, info);
}

std::string parseDatasetInfo(const std::string& text, const std::string& path, DatasetInfo& info) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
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
      if (result.depth.invalid_values.size() > 65536)
        return "'" + path + "': depth_invalid lists more values than a 16-bit image has";
      for (int v : result.depth.invalid_values)
        if (v < 0 || v > 65535) return "'" + path + "': depth_invalid value " + std::to_string(v) + " is outside 0..65535";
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
      // A shift beyond the image moves every depth pixel off it: a typo, not a calibration.
      if (!(std::fabs(result.depth_to_rgb.shift_u) <= CameraModel::kMaxSide &&
            std::fabs(result.depth_to_rgb.shift_v) <= CameraModel::kMaxSide))
        return "'" + path + "': depth_to_rgb shifts must be finite and within the image";
    }
    const std::string camera_error = result.camera.validate();
    if (!camera_error.empty()) return "'" + path + "': " + camera_error;
    if (!(result.depth.depth_scale > 0.0 && result.depth.depth_scale <= 1e6))
      return "'" + path + "': depth_scale must be positive and finite (raw units per metre, at most 1e6)";
    if (!result.groundtruth.empty() && !isSafeRelativePath(result.groundtruth))
      return "'" + path + "': groundtruth '" + result.groundtruth + "' is not a relative path without '..'";
    info = result;
  } catch (const YAML::Exception& e) {
    return "'" + path + "': " + e.what();
  }
  return {};
}

bool isSafeRelativePath(const std::string& path) {
  if (path.empty() || path[0] == '/') return false;
  for (char c : path)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.compare(start, end - start, "..") == 0 && end - start == 2) return false;
    start = end + 1;
  }
  return true;
}

namespace {

// A stamp ros::Time can hold (unsigned 32-bit seconds) and that is not garbage.
std::string checkStamp(double stamp) {
  if (!std::isfinite(stamp)) return "stamp is not finite";
  if (stamp < 0.0) return "stamp " + std::to_string(stamp) + " is negative";
  if (stamp > kMaxDatasetStamp) return "stamp " + std::to_string(stamp) + " is beyond " +
                                       std::to_string(static_cast<long long>(kMaxDatasetStamp)) + " s";
  return {};
}

// Whether the rest of a line holds only white space (a fifth field is a malformed line, not ignored).
bool onlySpaceLeft(std::istringstream& fields) {
  std::string extra;
  return !(fields >> extra) || extra[0] == '#';
}

}  // namespace

int parseAssociations(std::istream& in, std::vector<DatasetEntry>& entries, std::string& first_problem) {
  entries.clear();
  first_problem.clear();
  int skipped = 0, line_number = 0;
  std::string line;
  auto skip = [&](const std::string& why) {
    if (first_problem.empty()) first_problem = "line " + std::to_string(line_number) + ": " + why;
    ++skipped;
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    DatasetEntry e;
    if (!(fields >> e.rgb_stamp >> e.rgb_file >> e.depth_stamp >> e.depth_file) || !onlySpaceLeft(fields)) {
      skip("not 't_rgb rgb_file t_depth depth_file'");
      continue;
    }
    std::string error = checkStamp(e.rgb_stamp);
    if (error.empty()) error = checkStamp(e.depth_stamp);
    if (!error.empty()) {
      skip(error);
      continue;
    }
    if (!isSafeRelativePath(e.rgb_file) || !isSafeRelativePath(e.depth_file)) {
      skip("image paths must be relative to the dataset without '..'");
      continue;
    }
    entries.push_back(e);
  }
  return skipped;
}

int parseBaseOdometry(std::istream& in, std::vector<BaseOdometry>& poses, std::string& first_problem) {
  poses.clear();
  first_problem.clear();
  int skipped = 0, line_number = 0;
  std::string line;
  auto skip = [&](const std::string& why) {
    if (first_problem.empty()) first_problem = "line " + std::to_string(line_number) + ": " + why;
    ++skipped;
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    BaseOdometry o;
    if (!(fields >> o.stamp >> o.x >> o.y >> o.theta) || !onlySpaceLeft(fields)) {
      skip("not 't x y theta'");
      continue;
    }
    const std::string error = checkStamp(o.stamp);
    if (!error.empty()) {
      skip(error);
      continue;
    }
    if (!std::isfinite(o.x) || !std::isfinite(o.y) || !std::isfinite(o.theta) || std::fabs(o.x) > 1e6 ||
        std::fabs(o.y) > 1e6 || std::fabs(o.theta) > 1e6) {
      skip("pose is not finite or absurd (beyond 1e6 m or rad)");
      continue;
    }
    // The player publishes poses in stamp order while it walks through the frames.
    if (!poses.empty() && o.stamp < poses.back().stamp) {
      skip("stamp goes back in time");
      continue;
    }
    poses.push_back(o);
  }
  return skipped;
}

std::string TumDataset::open(const std::string& dir, RegistrationMode mode) {
  dir_ = dir;
  entries_.clear();
  skipped_lines_ = 0;
  first_skip_reason_.clear();
  registrar_ = DepthRegistrar();
  registration_note_.clear();
  const std::string error = readDatasetInfo(dir + "/dataset.yaml", info_);
  if (!error.empty()) return error;
  std::ifstream in(dir + "/associations.txt");
  if (!in) return "cannot open '" + dir + "/associations.txt'";
  skipped_lines_ = parseAssociations(in, entries_, first_skip_reason_);
  if (entries_.empty())
    return "'" + dir + "/associations.txt' lists no frames" +
           (first_skip_reason_.empty() ? std::string() : " (" + first_skip_reason_ + ")");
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

std::string formatTumTrajectory(const std::string& comment, const std::vector<TumPose>& poses) {
  std::ostringstream out;
  out << "# " << octomap_sink::withoutControlCharacters(comment) << "\n" << std::fixed;
  for (const TumPose& pose : poses) {
    const Eigen::Vector3d& p = pose.position;
    const Eigen::Quaterniond& q = pose.orientation;
    out.precision(6);
    out << pose.stamp;
    out.precision(7);
    out << " " << p.x() << " " << p.y() << " " << p.z() << " " << q.x() << " " << q.y() << " " << q.z() << " "
        << q.w() << "\n";
  }
  return out.str();
}

}  // namespace kinect_vo
