#include "kinect_vo/landmark_io.h"

// PCL's PCD format code (header writer, header and body reader) and nothing else of PCL.
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <random>
#include <set>
#include <sstream>

namespace kinect_vo {
namespace {

const char* const kDescriptorMagic = "KINECT_VO_DESCRIPTORS";
const char* const kSaveIdComment = "# kinect_vo_save_id ";
// Bounds of what a landmark file may declare; beyond them it is not one of ours (or not sane).
constexpr std::uint64_t kMaxFields = 64;
constexpr std::uint64_t kMaxDescriptorBytes = 4096;  // per landmark; ORB has 32
constexpr std::uint64_t kMaxHeaderLines = 1000;

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// A decimal number without sign, leading spaces or trailing characters, at most `max`.
bool parseCount(const std::string& word, std::uint64_t max, std::uint64_t& out) {
  if (word.empty() || word.size() > 20) return false;
  std::uint64_t value = 0;
  for (const char c : word) {
    if (c < '0' || c > '9') return false;
    const std::uint64_t digit = static_cast<std::uint64_t>(c - '0');
    if (digit > max || value > (max - digit) / 10) return false;  // value * 10 + digit > max
    value = value * 10 + digit;
  }
  out = value;
  return true;
}

std::string newSaveId() {
  static std::mt19937_64 random{
      std::random_device{}() ^ static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count())};
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  char text[20];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(random()));
  return text;
}

/// Reads one header line from `bytes` at `pos` (without the newline); false at the end.
bool nextLine(const std::string& bytes, std::size_t& pos, std::string& line) {
  if (pos >= bytes.size()) return false;
  const std::size_t end = bytes.find('\n', pos);
  line = bytes.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  pos = end == std::string::npos ? bytes.size() : end + 1;
  return true;
}

std::string readWholeFile(const std::string& path, std::string& bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::strerror(errno);
  std::ostringstream all;
  all << in.rdbuf();
  if (in.bad()) return "read error";
  bytes = all.str();
  return {};
}

}  // namespace

void collectLandmarks(const LandmarkMap& map, const Eigen::Isometry3d& target_T_world, SavedLandmarks& out) {
  const Eigen::Matrix3f r = target_T_world.linear().cast<float>();
  const Eigen::Vector3f t = target_T_world.translation().cast<float>();
  out.positions.clear();
  out.observations.clear();
  out.positions.reserve(map.landmarkCount());
  out.observations.reserve(map.landmarkCount());
  out.descriptors.create(0, map.descriptors().cols, CV_8U);
  const std::vector<Landmark>& all = map.landmarks();
  for (std::size_t id = 0; id < all.size(); ++id) {
    if (!all[id].alive()) continue;  // a culled slot
    out.positions.push_back(r * all[id].position + t);
    out.observations.push_back(all[id].observations);
    out.descriptors.push_back(map.descriptors().row(static_cast<int>(id)));
  }
}

std::string descriptorPathFor(const std::string& pcd_path) {
  if (endsWith(pcd_path, ".pcd")) return pcd_path.substr(0, pcd_path.size() - 4) + ".desc";
  return pcd_path + ".desc";
}

std::string saveLandmarks(const std::string& pcd_path, const SavedLandmarks& landmarks, bool binary) {
  if (pcd_path.empty()) return "empty file name";
  const std::size_t n = landmarks.size();
  if (landmarks.observations.size() != n || static_cast<std::size_t>(landmarks.descriptors.rows) != n)
    return "inconsistent landmarks: " + std::to_string(n) + " positions, " +
           std::to_string(landmarks.observations.size()) + " counts, " + std::to_string(landmarks.descriptors.rows) +
           " descriptors";
  if (n > 0 && landmarks.descriptors.type() != CV_8UC1) return "descriptors must be CV_8UC1";
  if (n > 0 &&
      (landmarks.descriptors.cols <= 0 || static_cast<std::uint64_t>(landmarks.descriptors.cols) > kMaxDescriptorBytes))
    return "descriptors must be 1.." + std::to_string(kMaxDescriptorBytes) + " bytes wide";
  for (const Eigen::Vector3f& p : landmarks.positions)
    if (!p.allFinite()) return "a landmark position is not finite: nothing saved";

  // The PCD header and binary body come from PCL (a PCLPointCloud2 of fields x y z float32, observations
  // uint32); the bytes go through writeFilesAtomically, since PCL's own writers write to a path in place.
  pcl::PCLPointCloud2 cloud;
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.height = 1;
  cloud.is_dense = true;
  const char* const names[] = {"x", "y", "z", "observations"};
  for (std::uint32_t k = 0; k < 4; ++k) {
    pcl::PCLPointField field;
    field.name = names[k];
    field.offset = 4 * k;
    field.datatype = k < 3 ? pcl::PCLPointField::FLOAT32 : pcl::PCLPointField::UINT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  cloud.point_step = 16;
  cloud.row_step = static_cast<std::uint32_t>(16 * n);
  const Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  const Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  pcl::PCDWriter writer;
  std::string pcd_text = binary ? writer.generateHeaderBinary(cloud, origin, orientation)
                                : writer.generateHeaderASCII(cloud, origin, orientation);
  // The save id rides in a comment after PCL's first line (PCL readers skip comments).
  const std::string save_id = newSaveId();
  pcd_text.insert(pcd_text.find('\n') + 1, kSaveIdComment + save_id + "\n");
  pcd_text += binary ? "DATA binary\n" : "DATA ascii\n";
  if (binary) {
    cloud.data.resize(n * 16);  // the binary body is the cloud's data as it is
    std::uint8_t* p = cloud.data.data();
    for (std::size_t i = 0; i < n; ++i, p += 16) {
      const uint32_t count = static_cast<uint32_t>(std::max(0, landmarks.observations[i]));
      std::memcpy(p, landmarks.positions[i].data(), 12);
      std::memcpy(p + 12, &count, 4);
    }
    pcd_text.append(cloud.data.begin(), cloud.data.end());
  } else {
    // PCL writes an ASCII body only into a file of its own (not atomically): the rows are written here,
    // with 9 significant digits so that every float reads back exactly.
    std::ostringstream rows;
    rows.imbue(std::locale::classic());
    rows.precision(9);
    for (std::size_t i = 0; i < n; ++i)
      rows << landmarks.positions[i].x() << " " << landmarks.positions[i].y() << " " << landmarks.positions[i].z()
           << " " << std::max(0, landmarks.observations[i]) << "\n";
    pcd_text += rows.str();
  }

  const std::size_t cols = n > 0 ? static_cast<std::size_t>(landmarks.descriptors.cols) : 0;
  std::string desc_text =
      std::string(kDescriptorMagic) + " 2 " + std::to_string(n) + " " + std::to_string(cols) + " " + save_id + "\n";
  const std::size_t header = desc_text.size();
  desc_text.resize(header + n * cols);
  for (std::size_t i = 0; i < n; ++i)
    std::memcpy(&desc_text[header + i * cols], landmarks.descriptors.ptr<uint8_t>(static_cast<int>(i)), cols);

  // Descriptors renamed first, positions last: the .pcd is what a user points map files at.
  return octomap_sink::writeFilesAtomically({{descriptorPathFor(pcd_path), desc_text}, {pcd_path, pcd_text}});
}

std::string parseLandmarks(const std::string& pcd_bytes, const std::string& desc_bytes, const std::string& source,
                           SavedLandmarks& out) {
  const std::string where = "'" + source + "'";
  // PCL's header reader sizes its buffer from POINTS and the field sizes as it meets them, stops at the
  // first line it does not know and reads what it cannot parse as it comes: given a hostile header it
  // allocates what the header asks. So the header is checked here first, every count against the bytes
  // there are, in 64-bit arithmetic; PCL reads it only after that, and what PCL made of it must agree.
  std::vector<std::string> fields;
  std::vector<std::uint64_t> sizes;
  std::vector<char> types;
  std::uint64_t points = 0, width = 0, height = 1;
  bool have_points = false, have_width = false;
  std::string data, line, save_id;
  std::size_t pos = 0;
  std::set<std::string> seen_keys;
  for (std::uint64_t lines = 0; data.empty() && nextLine(pcd_bytes, pos, line); ++lines) {
    if (lines >= kMaxHeaderLines)
      return where + ": no DATA line in the first " + std::to_string(kMaxHeaderLines) + " lines";
    if (line.compare(0, std::strlen(kSaveIdComment), kSaveIdComment) == 0) {
      save_id = line.substr(std::strlen(kSaveIdComment));
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::vector<std::string> values;
    for (std::string w; words >> w;) values.push_back(w);
    if (values.size() > kMaxFields)
      return where + ": " + key + " has more than " + std::to_string(kMaxFields) + " entries";
    static const char* const kKeys[] = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                        "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return key == k; }) == std::end(kKeys))
      return where + ": unknown header line '" + key.substr(0, 32) + "'";
    if (!seen_keys.insert(key).second) return where + ": " + key + " is given twice";
    auto single = [&](std::uint64_t& value) {
      return values.size() == 1 && parseCount(values[0], std::numeric_limits<std::uint64_t>::max(), value);
    };
    if (key == "FIELDS") {
      fields = values;
    } else if (key == "SIZE") {
      sizes.clear();
      for (const std::string& w : values) {
        std::uint64_t s = 0;
        if (!parseCount(w, 8, s) || (s != 1 && s != 2 && s != 4 && s != 8))
          return where + ": SIZE " + w + " is not 1, 2, 4 or 8";
        sizes.push_back(s);
      }
    } else if (key == "TYPE") {
      types.clear();
      for (const std::string& w : values) {
        if (w.size() != 1 || (w[0] != 'F' && w[0] != 'U' && w[0] != 'I'))
          return where + ": TYPE " + w + " is not F, U or I";
        types.push_back(w[0]);
      }
    } else if (key == "COUNT") {
      for (const std::string& w : values)
        if (w != "1") return where + ": COUNT other than 1 is not supported";
    } else if (key == "POINTS") {
      if (!single(points)) return where + ": POINTS is not a count";
      have_points = true;
    } else if (key == "WIDTH") {
      if (!single(width)) return where + ": WIDTH is not a count";
      have_width = true;
    } else if (key == "HEIGHT") {
      if (!single(height)) return where + ": HEIGHT is not a count";
    } else if (key == "VIEWPOINT") {
      if (values.size() != 7) return where + ": VIEWPOINT needs 7 values (tx ty tz qw qx qy qz)";
    } else if (key == "DATA") {
      if (values.size() != 1) return where + ": bad DATA line";
      data = values[0];
    }
  }
  if (data.empty()) return where + " has no DATA line";
  if (pos > std::numeric_limits<unsigned int>::max()) return where + ": its header is longer than 4 GiB";
  if (data != "ascii" && data != "binary") return where + ": DATA " + data + " is not supported";
  if (fields.size() < 3 || fields[0] != "x" || fields[1] != "y" || fields[2] != "z")
    return where + ": the first fields must be x y z";
  if (sizes.size() != fields.size() || types.size() != fields.size())
    return where + ": FIELDS, SIZE and TYPE differ in length";
  for (int k = 0; k < 3; ++k)
    if (sizes[k] != 4 || types[k] != 'F') return where + ": x y z must be 4-byte floats";
  for (std::size_t k = 0; k < fields.size(); ++k)  // PCL has no 1- or 2-byte float
    if (types[k] == 'F' && sizes[k] < 4)
      return where + ": field " + fields[k] + " is a float of " + std::to_string(sizes[k]) + " bytes";
  if (!have_points) return where + " lacks POINTS";
  if (have_width) {
    // 64-bit product without wrapping: width x height must be POINTS exactly.
    if (height != 0 && width > std::numeric_limits<std::uint64_t>::max() / height)
      return where + ": WIDTH x HEIGHT overflows";
    if (width * height != points)
      return where + ": WIDTH x HEIGHT (" + std::to_string(width) + " x " + std::to_string(height) +
             ") is not POINTS (" + std::to_string(points) + ")";
  }
  std::uint64_t row_bytes = 0;
  std::vector<std::uint64_t> offsets;
  int observations_field = -1;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    offsets.push_back(row_bytes);
    row_bytes += sizes[k];  // at most 64 fields of 8 bytes: no overflow
    if (fields[k] == "observations") observations_field = static_cast<int>(k);
  }
  if (observations_field >= 0 && (sizes[observations_field] != 4 || types[observations_field] == 'F'))
    observations_field = -1;  // an unexpected layout: counts are optional, so fall back to 1

  // The declared count must fit in the bytes there are before anything is allocated: a binary row is
  // row_bytes long, an ascii row at least two characters per field ("0 0 0\n").
  const std::uint64_t body = pcd_bytes.size() - pos;
  const std::uint64_t min_row = data == "binary" ? row_bytes : 2 * fields.size();
  if (points > body / min_row)
    return where + " declares " + std::to_string(points) + " points but holds " + std::to_string(body) +
           " bytes of data: it is truncated or its header is wrong";

  // The descriptor file: header, then rows x cols bytes.
  const std::string desc_where = "the descriptor file of " + where;
  std::size_t desc_pos = 0;
  if (!nextLine(desc_bytes, desc_pos, line) || desc_pos > desc_bytes.size()) return desc_where + " is empty";
  std::istringstream header(line);
  std::vector<std::string> words;
  for (std::string w; header >> w;) words.push_back(w);
  std::uint64_t version = 0, rows = 0, cols = 0;
  if (words.size() < 4 || words[0] != kDescriptorMagic || !parseCount(words[1], 2, version) || version < 1 ||
      !parseCount(words[2], std::numeric_limits<std::uint64_t>::max(), rows) ||
      !parseCount(words[3], kMaxDescriptorBytes, cols) || words.size() != (version == 1 ? 4u : 5u))
    return desc_where + " is not a kinect_vo descriptor file";
  const std::string desc_id = version >= 2 ? words[4] : std::string();
  if (desc_id != save_id)
    return desc_where + " belongs to another save (save id '" + desc_id + "', the positions have '" + save_id +
           "'): the pair is mismatched, e.g. a save was interrupted between its two files; save again";
  if (rows != points)
    return desc_where + " has " + std::to_string(rows) + " descriptors for " + std::to_string(points) + " landmarks";
  if (cols == 0 && rows > 0) return desc_where + ": bad descriptor width";
  const std::uint64_t desc_body = desc_bytes.size() - desc_pos;
  if (rows > 0 && rows > desc_body / cols) return desc_where + " is truncated";
  if (rows * cols != desc_body)
    return desc_where + " has " + std::to_string(desc_body - rows * cols) + " bytes after its descriptors";
  if (rows > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) return where + ": too many landmarks";

  // PCL reads the header that passed, given only the header lines: its reader goes on past DATA and would
  // parse a binary body's first bytes as one more header line.
  pcl::PCLPointCloud2 cloud;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int pcd_version = 0, data_type = 0;
  unsigned int data_idx = 0;
  pcl::PCDReader reader;
  try {
    std::istringstream header_lines(pcd_bytes.substr(0, pos));
    if (reader.readHeader(header_lines, cloud, origin, orientation, pcd_version, data_type, data_idx) != 0)
      return where + ": PCL refuses its header";
  } catch (const std::exception& e) {
    return where + ": PCL refuses its header (" + e.what() + ")";
  }
  // What PCL made of it must be what was checked: the same points, row layout and fields, and a buffer
  // of exactly POINTS rows (readBodyBinary copies that many bytes from the body).
  bool same = std::uint64_t(cloud.width) * cloud.height == points && cloud.point_step == row_bytes &&
              cloud.data.size() == points * row_bytes && cloud.fields.size() == fields.size() &&
              data_type == (data == "binary" ? 1 : 0);
  for (std::size_t k = 0; same && k < fields.size(); ++k)
    same = cloud.fields[k].name == fields[k] && cloud.fields[k].offset == offsets[k] && cloud.fields[k].count == 1;
  if (!same) return where + ": PCL reads its header differently (a header this reader does not understand)";

  SavedLandmarks result;
  result.positions.resize(points);
  result.observations.assign(points, 1);
  if (data == "binary") {
    if (points > 0 &&
        reader.readBodyBinary(reinterpret_cast<const unsigned char*>(pcd_bytes.data()), cloud, pcd_version,
                              /*compressed=*/false, static_cast<unsigned int>(pos)) != 0)
      return where + ": PCL cannot read its data";
    const std::uint8_t* row = cloud.data.data();
    for (std::uint64_t i = 0; i < points; ++i, row += row_bytes) {
      std::memcpy(result.positions[i].data(), row, 12);
      if (observations_field >= 0) {
        uint32_t count = 0;
        std::memcpy(&count, row + offsets[observations_field], 4);
        // An int in memory; a count beyond (a signed field's negative values, or > INT_MAX) is clamped.
        const std::int64_t value = cloud.fields[observations_field].datatype == pcl::PCLPointField::INT32
                                       ? static_cast<std::int64_t>(static_cast<std::int32_t>(count))
                                       : static_cast<std::int64_t>(count);
        result.observations[i] = static_cast<int>(std::clamp<std::int64_t>(value, 0, std::numeric_limits<int>::max()));
      }
    }
  } else {
    // The rows are read here, not by PCL's readBodyASCII (PCL 1.13): it takes a word that is no number for
    // 0 ("0 0 x 2" loads with z = 0), "-5" in an unsigned field for 4294967291 and "1e20" for 0, and keeps a
    // row with too few words as a point of zeros; this reader refuses the first and the last and clamps the
    // counts (LandmarkIo.NonFiniteAndOutOfRangeValuesAreRefusedOrClamped).
    for (std::uint64_t i = 0; i < points; ++i) {
      if (!nextLine(pcd_bytes, pos, line)) return where + " is truncated";
      std::istringstream values(line);
      std::vector<double> v(fields.size(), 0.0);
      for (std::size_t k = 0; k < fields.size(); ++k)
        if (!(values >> v[k])) return where + ": bad point line " + std::to_string(i);
      for (int k = 0; k < 3; ++k)  // a double beyond float's range has no float value (undefined cast)
        if (!(std::abs(v[k]) <= std::numeric_limits<float>::max())) return where + " holds a non-finite position";
      result.positions[i] =
          Eigen::Vector3f(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
      if (observations_field >= 0) {
        const double count = v[observations_field];
        if (!std::isfinite(count))
          return where + ": observation count of point " + std::to_string(i) + " is not finite";
        result.observations[i] = static_cast<int>(std::clamp(count, 0.0, double(std::numeric_limits<int>::max())));
      }
    }
  }
  for (const Eigen::Vector3f& p : result.positions)
    if (!p.allFinite()) return where + " holds a non-finite position";

  if (rows == 0) {
    result.descriptors.release();
  } else {
    result.descriptors.create(static_cast<int>(rows), static_cast<int>(cols), CV_8UC1);
    std::memcpy(result.descriptors.data, desc_bytes.data() + desc_pos, rows * cols);
  }
  out = std::move(result);
  return {};
}

std::string loadLandmarks(const std::string& pcd_path, SavedLandmarks& out) {
  std::string pcd_bytes, desc_bytes;
  std::string why = readWholeFile(pcd_path, pcd_bytes);
  if (!why.empty()) return "cannot open '" + pcd_path + "': " + why;
  const std::string desc_path = descriptorPathFor(pcd_path);
  why = readWholeFile(desc_path, desc_bytes);
  if (!why.empty()) return "cannot open the descriptor file '" + desc_path + "': " + why;
  return parseLandmarks(pcd_bytes, desc_bytes, pcd_path, out);
}

void seedFrameFromLandmarks(const SavedLandmarks& landmarks, const CameraModel& camera, double stamp,
                            FrameFeatures& out) {
  out = FrameFeatures();
  out.stamp = stamp;
  out.camera = camera;
  out.mask_fraction = 1.0;
  out.features.points = landmarks.positions;
  out.features.descriptors = landmarks.descriptors.clone();
  out.features.detected = static_cast<int>(landmarks.size());
  out.features.keypoints.reserve(landmarks.size());
  for (const Eigen::Vector3f& p : landmarks.positions) {
    // Only the pixel of a matched current-frame feature is ever used; these are never queried.
    const float z = p.z() != 0.0f ? p.z() : 1.0f;
    out.features.keypoints.emplace_back(static_cast<float>(camera.fx * p.x() / z + camera.cx),
                                        static_cast<float>(camera.fy * p.y() / z + camera.cy), 31.0f);
  }
}

}  // namespace kinect_vo
