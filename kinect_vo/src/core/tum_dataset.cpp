#include "kinect_vo/tum_dataset.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <octomap_sink/safe_files.h>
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
        if (v < 0 || v > 65535)
          return "'" + path + "': depth_invalid value " + std::to_string(v) + " is outside 0..65535";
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
  if (stamp > kMaxDatasetStamp)
    return "stamp " + std::to_string(stamp) + " is beyond " + std::to_string(static_cast<long long>(kMaxDatasetStamp)) +
           " s";
  return {};
}

// A base pose a dataset may carry: finite and within 1e6 m and rad.
bool poseOk(const BaseOdometry& o) {
  return std::isfinite(o.x) && std::isfinite(o.y) && std::isfinite(o.theta) && std::fabs(o.x) <= 1e6 &&
         std::fabs(o.y) <= 1e6 && std::fabs(o.theta) <= 1e6;
}

// Whether the rest of a line holds only white space (a fifth field is a malformed line, not ignored).
bool onlySpaceLeft(std::istringstream& fields) {
  std::string extra;
  return !(fields >> extra) || extra[0] == '#';
}

// The line loop of every TUM index file: '#' lines and empty lines are comments, a trailing '\r' (a file
// from Windows) is dropped, and each other line goes to `parse_line`, which returns why it is refused (empty
// when it is kept). Returns the count refused; the first one's reason goes to `first_problem`.
template <typename ParseLine>
int parseIndexLines(std::istream& in, std::string& first_problem, ParseLine parse_line) {
  first_problem.clear();
  int skipped = 0, line_number = 0;
  std::string line;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    const std::string why = parse_line(fields);
    if (why.empty()) continue;
    if (first_problem.empty()) first_problem = "line " + std::to_string(line_number) + ": " + why;
    ++skipped;
  }
  return skipped;
}

}  // namespace

int parseAssociations(std::istream& in, std::vector<DatasetEntry>& entries, std::string& first_problem) {
  entries.clear();
  return parseIndexLines(in, first_problem, [&](std::istringstream& fields) -> std::string {
    DatasetEntry e;
    if (!(fields >> e.rgb_stamp >> e.rgb_file >> e.depth_stamp >> e.depth_file) || !onlySpaceLeft(fields))
      return "not 't_rgb rgb_file t_depth depth_file'";
    std::string error = checkStamp(e.rgb_stamp);
    if (error.empty()) error = checkStamp(e.depth_stamp);
    if (!error.empty()) return error;
    if (!isSafeRelativePath(e.rgb_file) || !isSafeRelativePath(e.depth_file))
      return "image paths must be relative to the dataset without '..'";
    entries.push_back(e);
    return {};
  });
}

int parseBaseOdometry(std::istream& in, std::vector<BaseOdometry>& poses, std::string& first_problem) {
  poses.clear();
  return parseIndexLines(in, first_problem, [&](std::istringstream& fields) -> std::string {
    BaseOdometry o;
    if (!(fields >> o.stamp >> o.x >> o.y >> o.theta) || !onlySpaceLeft(fields)) return "not 't x y theta'";
    const std::string error = checkStamp(o.stamp);
    if (!error.empty()) return error;
    if (!poseOk(o)) return "pose is not finite or absurd (beyond 1e6 m or rad)";
    // The player publishes poses in stamp order while it walks through the frames.
    if (!poses.empty() && o.stamp < poses.back().stamp) return "stamp goes back in time";
    poses.push_back(o);
    return {};
  });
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
      registration_note_ = "depth is not registered to colour and the registration could not be estimated (" + error +
                           "); treated as registered";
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
    out << " " << p.x() << " " << p.y() << " " << p.z() << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w()
        << "\n";
  }
  return out.str();
}

namespace {

// The shortest text that reads back as the same double ("525", "0.1", "517.306408").
std::string shortestNumber(double value) {
  char text[64];
  const std::to_chars_result r = std::to_chars(text, text + sizeof(text), value);
  return std::string(text, r.ptr);
}

// A name as it may appear in the files: no control characters (a newline in it would add a line to rgb.txt
// or a key to dataset.yaml), no quotes or backslashes (it is written in quotes).
std::string safeName(const std::string& name) {
  std::string out;
  for (const char c : octomap_sink::withoutControlCharacters(name))
    if (c != '\'' && c != '"' && c != '\\') out.push_back(c);
  return out;
}

}  // namespace

std::string formatDatasetInfo(const DatasetInfo& info, int frames) {
  const CameraModel& c = info.camera;
  std::ostringstream yaml;
  yaml << "name: \"" << safeName(info.name) << "\"\n";
  yaml << "frames: " << frames << "\n";
  yaml << "width: " << c.width << "\n";
  yaml << "height: " << c.height << "\n";
  yaml << "fx: " << shortestNumber(c.fx) << "\n";
  yaml << "fy: " << shortestNumber(c.fy) << "\n";
  yaml << "cx: " << shortestNumber(c.cx) << "\n";
  yaml << "cy: " << shortestNumber(c.cy) << "\n";
  yaml << "distortion: [";
  for (std::size_t i = 0; i < c.distortion.size(); ++i) yaml << (i ? ", " : "") << shortestNumber(c.distortion[i]);
  yaml << "]   # k1 k2 p1 p2 k3\n";
  yaml << "depth_scale: " << shortestNumber(info.depth.depth_scale) << "   # depth PNG value / depth_scale = metres\n";
  const std::vector<int>& invalid = info.depth.invalid_values;
  if (invalid.size() == 1) {
    yaml << "depth_invalid: " << invalid[0] << "\n";
  } else {
    yaml << "depth_invalid: [";
    for (std::size_t i = 0; i < invalid.size(); ++i) yaml << (i ? ", " : "") << invalid[i];
    yaml << "]\n";
  }
  yaml << "depth_registered_to_rgb: " << (info.depth_registered_to_rgb ? "true" : "false") << "\n";
  if (info.has_depth_to_rgb)
    yaml << "depth_to_rgb: {scale: " << shortestNumber(info.depth_to_rgb.scale)
         << ", shift_u: " << shortestNumber(info.depth_to_rgb.shift_u)
         << ", shift_v: " << shortestNumber(info.depth_to_rgb.shift_v) << "}\n";
  // Double quotes: a file name such as "yes" or "123" stays a string.
  if (!info.groundtruth.empty()) yaml << "groundtruth: \"" << safeName(info.groundtruth) << "\"\n";
  return yaml.str();
}

std::optional<BaseOdometry> baseOdometryAt(const std::deque<BaseOdometry>& odometry, double t, double tolerance) {
  if (odometry.empty() || !std::isfinite(t)) return std::nullopt;
  auto at = [t](BaseOdometry pose) {
    pose.stamp = t;
    return pose;
  };
  if (t <= odometry.front().stamp) {
    if (odometry.front().stamp - t > tolerance) return std::nullopt;
    return at(odometry.front());
  }
  for (std::size_t i = 1; i < odometry.size(); ++i) {
    const BaseOdometry& a = odometry[i - 1];
    const BaseOdometry& b = odometry[i];
    if (t > b.stamp) continue;
    const double span = b.stamp - a.stamp;
    if (span > 2.0 * tolerance) return std::nullopt;  // a gap in the odometry around the frame
    const double w = span > 0.0 ? (t - a.stamp) / span : 0.0;
    BaseOdometry p;
    p.stamp = t;
    p.x = a.x + w * (b.x - a.x);
    p.y = a.y + w * (b.y - a.y);
    p.theta = std::remainder(a.theta + w * std::remainder(b.theta - a.theta, 2.0 * M_PI), 2.0 * M_PI);
    return p;
  }
  if (t - odometry.back().stamp > tolerance) return std::nullopt;
  return at(odometry.back());
}

namespace {

namespace fs = std::filesystem;

std::string stampName(double t) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.6f", t);
  return text;
}

// Creates `path` as a new, empty file: refuses one that exists already, a symlink included (an ofstream
// would follow it and truncate whatever it points to).
bool createNewFile(const std::string& path, std::string& error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

// PNG bytes of `image`, written through the project's atomic writer: a reader (or a crash) never sees half an
// image, and a planted symlink is not followed. Not flushed to disk one by one (at 30 Hz that would stall the
// recorder); a power cut may lose the last frames, never mix them.
bool writePng(const std::string& path, const cv::Mat& image, std::string& error) {
  // Fast PNG compression: the recorder must keep up with 30 Hz on a laptop CPU.
  const std::vector<int> png{cv::IMWRITE_PNG_COMPRESSION, 1};
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes, png)) {
    error = "cannot encode " + path;
    return false;
  }
  error = octomap_sink::writeFileAtomically(path, std::string(bytes.begin(), bytes.end()), false);
  return error.empty();
}

cv::Mat depthToMillimetres(const cv::Mat& depth) {
  if (depth.type() == CV_16UC1) return depth;
  cv::Mat mm(depth.size(), CV_16UC1, cv::Scalar(0));
  for (int r = 0; r < depth.rows; ++r) {
    const float* in = depth.ptr<float>(r);
    uint16_t* out = mm.ptr<uint16_t>(r);
    for (int c = 0; c < depth.cols; ++c) {
      const double m = in[c];
      // Rounded before the range check: 65.535 m as a float is a hair above 65535 mm.
      const double rounded = std::isfinite(m) && m > 0.0 ? std::round(m * 1000.0) : 0.0;
      out[c] = rounded <= 65535.0 ? static_cast<uint16_t>(rounded) : 0;
    }
  }
  return mm;
}

}  // namespace

TumDatasetWriter::~TumDatasetWriter() { close(); }

bool TumDatasetWriter::open(const std::string& directory, const std::string& name, std::string& error) {
  close();
  std::error_code ec;
  const fs::path dir(directory);
  if (fs::exists(dir / "dataset.yaml", ec)) {
    error = directory + " already holds a dataset (dataset.yaml); choose another output_dir";
    return false;
  }
  fs::create_directories(dir / "rgb", ec);
  if (!ec) fs::create_directories(dir / "depth", ec);
  if (ec) {
    error = "cannot create " + directory + ": " + ec.message();
    return false;
  }
  directory_ = directory;
  info_ = DatasetInfo();
  info_.name = safeName(name);
  info_.camera.width = info_.camera.height = 0;  // unknown until setCamera or the first frame
  info_.depth.depth_scale = kDepthScale;
  info_.depth.invalid_values = {0};
  info_.depth_registered_to_rgb = true;
  have_camera_ = false;
  frames_ = 0;
  // The index files grow by a line per frame, so they are appended to, not replaced; each must be new.
  for (const char* index : {"rgb.txt", "depth.txt", "associations.txt", "odometry.txt"})
    if (!createNewFile((dir / index).string(), error)) return false;
  rgb_txt_.open(dir / "rgb.txt", std::ios::app);
  depth_txt_.open(dir / "depth.txt", std::ios::app);
  associations_txt_.open(dir / "associations.txt", std::ios::app);
  odometry_txt_.open(dir / "odometry.txt", std::ios::app);
  if (!rgb_txt_ || !depth_txt_ || !associations_txt_ || !odometry_txt_) {
    error = "cannot write the index files in " + directory;
    return false;
  }
  rgb_txt_ << "# color images\n# file: '" << info_.name << "'\n# timestamp filename\n";
  depth_txt_ << "# depth maps\n# file: '" << info_.name << "'\n# timestamp filename\n";
  associations_txt_ << "# t_rgb rgb_file t_depth depth_file\n";
  odometry_txt_ << "# base odometry per frame: t x y theta [s m m rad]\n";
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_}) f->flush();
  open_ = true;
  return writeYaml(error);
}

void TumDatasetWriter::setCamera(const CameraModel& camera, bool depth_registered_to_rgb) {
  info_.camera = camera;
  info_.depth_registered_to_rgb = depth_registered_to_rgb;
  have_camera_ = true;
  std::string ignored;
  if (open_) writeYaml(ignored);
}

bool TumDatasetWriter::addFrame(double t_rgb, const cv::Mat& bgr, double t_depth, const cv::Mat& depth,
                                const BaseOdometry& base, std::string& error) {
  if (!open_) {
    error = "dataset not open";
    return false;
  }
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    error = "colour frame must be 8-bit, 3 channels";
    return false;
  }
  if (depth.empty() || (depth.type() != CV_16UC1 && depth.type() != CV_32FC1)) {
    error = "depth frame must be 16UC1 [mm] or 32FC1 [m]";
    return false;
  }
  // What the readers would skip is refused here: every line written is one TumDataset and parseBaseOdometry keep.
  std::string stamp_error = checkStamp(t_rgb);
  if (stamp_error.empty()) stamp_error = checkStamp(t_depth);
  if (!stamp_error.empty()) {
    error = "frame refused: " + stamp_error;
    return false;
  }
  if (!poseOk(base)) {
    error = "frame refused: base pose is not finite or absurd (beyond 1e6 m or rad)";
    return false;
  }
  const std::string rgb_file = "rgb/" + stampName(t_rgb) + ".png";
  const std::string depth_file = "depth/" + stampName(t_depth) + ".png";
  const fs::path dir(directory_);
  try {
    if (!writePng((dir / rgb_file).string(), bgr, error) ||
        !writePng((dir / depth_file).string(), depthToMillimetres(depth), error))
      return false;
  } catch (const cv::Exception& e) {
    error = std::string("PNG encoding failed: ") + e.what();
    return false;
  }
  rgb_txt_ << stampName(t_rgb) << ' ' << rgb_file << '\n';
  depth_txt_ << stampName(t_depth) << ' ' << depth_file << '\n';
  associations_txt_ << stampName(t_rgb) << ' ' << rgb_file << ' ' << stampName(t_depth) << ' ' << depth_file << '\n';
  odometry_txt_ << stampName(t_rgb) << ' ' << std::setprecision(9) << base.x << ' ' << base.y << ' ' << base.theta
                << '\n';
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_}) f->flush();
  if (!have_camera_) {
    info_.camera.width = bgr.cols;
    info_.camera.height = bgr.rows;
  }
  ++frames_;
  return writeYaml(error);
}

bool TumDatasetWriter::writeYaml(std::string& error) const {
  // Atomic: a reader never sees half a file.
  error = octomap_sink::writeFileAtomically((fs::path(directory_) / "dataset.yaml").string(),
                                            formatDatasetInfo(info_, frames_));
  return error.empty();
}

void TumDatasetWriter::close() {
  if (!open_) return;
  std::string ignored;
  writeYaml(ignored);
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_}) f->close();
  open_ = false;
}

}  // namespace kinect_vo
