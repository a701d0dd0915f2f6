#include "kinect_vo/landmark_io.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace kinect_vo {
namespace {

const char* const kDescriptorMagic = "KINECT_VO_DESCRIPTORS";

// Writes `content` into a new temporary file beside `path`; returns its name in `temp`, or an error.
std::string writeTemporary(const std::string& path, const std::string& content, std::string& temp) {
  // The rename would replace a device (/dev/full, /dev/null) or a pipe by a regular file when run as root.
  struct stat existing;
  if (::stat(path.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode))
    return "'" + path + "' exists and is not a regular file: not replaced";
  temp = path + ".tmp." + std::to_string(::getpid());
  FILE* f = std::fopen(temp.c_str(), "wb");
  if (!f) return "cannot create '" + temp + "': " + std::strerror(errno);
  const bool written = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const int write_errno = errno;
  // fsync so a crash right after the rename cannot leave an empty file under the final name.
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed) {
    std::remove(temp.c_str());
    return "cannot write '" + temp + "': " + std::strerror(written ? errno : write_errno);
  }
  return {};
}

std::string renameOver(const std::string& temp, const std::string& path) {
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string error = "cannot rename '" + temp + "' to '" + path + "': " + std::strerror(errno);
    std::remove(temp.c_str());
    return error;
  }
  return {};
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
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

std::string writeFileAtomically(const std::string& path, const std::string& content) {
  if (path.empty()) return "empty file name";
  std::string temp;
  const std::string error = writeTemporary(path, content, temp);
  if (!error.empty()) return error;
  return renameOver(temp, path);
}

std::string saveLandmarks(const std::string& pcd_path, const SavedLandmarks& landmarks, bool binary) {
  if (pcd_path.empty()) return "empty file name";
  const std::size_t n = landmarks.size();
  if (landmarks.observations.size() != n || static_cast<std::size_t>(landmarks.descriptors.rows) != n)
    return "inconsistent landmarks: " + std::to_string(n) + " positions, " +
           std::to_string(landmarks.observations.size()) + " counts, " +
           std::to_string(landmarks.descriptors.rows) + " descriptors";
  if (n > 0 && landmarks.descriptors.type() != CV_8UC1) return "descriptors must be CV_8UC1";

  std::ostringstream pcd;
  pcd << "# .PCD v0.7 - kinect_vo landmark map\nVERSION 0.7\nFIELDS x y z observations\nSIZE 4 4 4 4\n"
      << "TYPE F F F U\nCOUNT 1 1 1 1\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n
      << "\nDATA " << (binary ? "binary" : "ascii") << "\n";
  std::string pcd_text = pcd.str();
  if (binary) {
    const std::size_t header = pcd_text.size();
    pcd_text.resize(header + n * 16);
    char* p = &pcd_text[header];
    for (std::size_t i = 0; i < n; ++i, p += 16) {
      const uint32_t count = static_cast<uint32_t>(std::max(0, landmarks.observations[i]));
      std::memcpy(p, landmarks.positions[i].data(), 12);
      std::memcpy(p + 12, &count, 4);
    }
  } else {
    std::ostringstream rows;
    rows.precision(9);
    for (std::size_t i = 0; i < n; ++i)
      rows << landmarks.positions[i].x() << " " << landmarks.positions[i].y() << " " << landmarks.positions[i].z()
           << " " << std::max(0, landmarks.observations[i]) << "\n";
    pcd_text += rows.str();
  }

  const int cols = n > 0 ? landmarks.descriptors.cols : 0;
  std::string desc_text = std::string(kDescriptorMagic) + " 1 " + std::to_string(n) + " " + std::to_string(cols) + "\n";
  const std::size_t header = desc_text.size();
  desc_text.resize(header + n * cols);
  for (std::size_t i = 0; i < n; ++i)
    std::memcpy(&desc_text[header + i * cols], landmarks.descriptors.ptr<uint8_t>(static_cast<int>(i)), cols);

  // Both temporary files first, so a failure (full disk, unwritable directory) replaces neither.
  const std::string desc_path = descriptorPathFor(pcd_path);
  std::string desc_temp, pcd_temp;
  std::string error = writeTemporary(desc_path, desc_text, desc_temp);
  if (!error.empty()) return error;
  error = writeTemporary(pcd_path, pcd_text, pcd_temp);
  if (!error.empty()) {
    std::remove(desc_temp.c_str());
    return error;
  }
  error = renameOver(desc_temp, desc_path);
  if (!error.empty()) {
    std::remove(pcd_temp.c_str());
    return error;
  }
  return renameOver(pcd_temp, pcd_path);
}

std::string loadLandmarks(const std::string& pcd_path, SavedLandmarks& out) {
  std::ifstream in(pcd_path, std::ios::binary);
  if (!in) return "cannot open '" + pcd_path + "'";
  std::vector<std::string> fields;
  std::vector<int> sizes;
  std::vector<char> types;
  long points = -1;
  std::string data, line;
  while (data.empty() && std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "FIELDS") {
      for (std::string w; words >> w;) fields.push_back(w);
    } else if (key == "SIZE") {
      for (int s; words >> s;) sizes.push_back(s);
    } else if (key == "TYPE") {
      for (char c; words >> c;) types.push_back(c);
    } else if (key == "COUNT") {
      for (int c; words >> c;)
        if (c != 1) return "'" + pcd_path + "': COUNT other than 1 is not supported";
    } else if (key == "POINTS") {
      words >> points;
    } else if (key == "DATA") {
      words >> data;
    }
  }
  if (data.empty()) return "'" + pcd_path + "' has no DATA line";
  if (data != "ascii" && data != "binary") return "'" + pcd_path + "': DATA " + data + " is not supported";
  if (fields.size() < 3 || fields[0] != "x" || fields[1] != "y" || fields[2] != "z")
    return "'" + pcd_path + "': the first fields must be x y z";
  if (sizes.size() != fields.size() || types.size() != fields.size())
    return "'" + pcd_path + "': FIELDS, SIZE and TYPE differ in length";
  for (int k = 0; k < 3; ++k)
    if (sizes[k] != 4 || types[k] != 'F') return "'" + pcd_path + "': x y z must be 4-byte floats";
  if (points < 0) return "'" + pcd_path + "' lacks POINTS";
  int observations_field = -1, row_bytes = 0;
  std::vector<int> offsets;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    offsets.push_back(row_bytes);
    row_bytes += sizes[k];
    if (fields[k] == "observations") observations_field = static_cast<int>(k);
  }
  if (observations_field >= 0 && (sizes[observations_field] != 4 || types[observations_field] == 'F'))
    observations_field = -1;  // an unexpected layout: counts are optional, so fall back to 1

  SavedLandmarks result;
  result.positions.resize(points);
  result.observations.assign(points, 1);
  if (data == "binary") {
    std::vector<char> row(row_bytes);
    for (long i = 0; i < points; ++i) {
      if (!in.read(row.data(), row_bytes)) return "'" + pcd_path + "' is truncated";
      std::memcpy(result.positions[i].data(), row.data(), 12);
      if (observations_field >= 0) {
        uint32_t count = 0;
        std::memcpy(&count, row.data() + offsets[observations_field], 4);
        result.observations[i] = static_cast<int>(count);
      }
    }
  } else {
    for (long i = 0; i < points; ++i) {
      if (!std::getline(in, line)) return "'" + pcd_path + "' is truncated";
      std::istringstream values(line);
      std::vector<double> v(fields.size(), 0.0);
      for (std::size_t k = 0; k < fields.size(); ++k)
        if (!(values >> v[k])) return "'" + pcd_path + "': bad point line " + std::to_string(i);
      result.positions[i] = Eigen::Vector3f(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
      if (observations_field >= 0) result.observations[i] = static_cast<int>(v[observations_field]);
    }
  }

  const std::string desc_path = descriptorPathFor(pcd_path);
  std::ifstream desc(desc_path, std::ios::binary);
  if (!desc) return "cannot open the descriptor file '" + desc_path + "'";
  std::string magic;
  int version = 0;
  long rows = -1, cols = -1;
  if (!std::getline(desc, line)) return "'" + desc_path + "' is empty";
  std::istringstream header(line);
  if (!(header >> magic >> version >> rows >> cols) || magic != kDescriptorMagic || version != 1)
    return "'" + desc_path + "' is not a kinect_vo descriptor file";
  if (rows != points) return "'" + desc_path + "' has " + std::to_string(rows) + " descriptors for " +
                             std::to_string(points) + " landmarks";
  if (cols <= 0 && rows > 0) return "'" + desc_path + "': bad descriptor width";
  result.descriptors.create(static_cast<int>(rows), static_cast<int>(std::max(1L, cols)), CV_8UC1);
  if (rows == 0) {
    result.descriptors.release();
  } else if (!desc.read(reinterpret_cast<char*>(result.descriptors.data), rows * cols)) {
    return "'" + desc_path + "' is truncated";
  }
  for (const Eigen::Vector3f& p : result.positions)
    if (!p.allFinite()) return "'" + pcd_path + "' holds a non-finite position";
  out = std::move(result);
  return {};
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
