#pragma once
// Reading a TUM-format RGB-D directory (associations.txt, rgb/, depth/) with its dataset.yaml.

#include <string>
#include <vector>

#include "kinect_vo/rgbd_frame.h"

namespace kinect_vo {

/// What dataset.yaml says about a sequence.
struct DatasetInfo {
  std::string name;
  CameraModel camera;
  DepthEncoding depth;
  bool depth_registered_to_rgb = true;
  std::string groundtruth;   ///< file name of the ground truth inside the directory, may be empty
};

struct DatasetEntry {
  double rgb_stamp = 0.0;    ///< [s]
  std::string rgb_file;      ///< relative to the directory
  double depth_stamp = 0.0;  ///< [s]
  std::string depth_file;    ///< relative to the directory
};

class TumDataset {
 public:
  /// Reads `dir`/dataset.yaml and `dir`/associations.txt. Returns an empty string on success, else why not.
  /// Malformed association lines are skipped and counted (see skippedLines()).
  std::string open(const std::string& dir);

  std::size_t size() const { return entries_.size(); }
  const DatasetInfo& info() const { return info_; }
  const std::vector<DatasetEntry>& entries() const { return entries_; }
  int skippedLines() const { return skipped_lines_; }
  const std::string& directory() const { return dir_; }

  /// Decodes frame `index` into `frame` (stamp = the RGB stamp). Returns an empty string on success, else
  /// the reason (unreadable, truncated or missing file, unsupported depth encoding); `frame` is then unusable.
  std::string load(std::size_t index, RgbdFrame& frame) const;

 private:
  std::string dir_;
  DatasetInfo info_;
  std::vector<DatasetEntry> entries_;
  int skipped_lines_ = 0;
};

/// Parses a dataset.yaml file (schema of the shared data: fx fy cx cy width height distortion depth_scale
/// depth_invalid (a number or a list) depth_registered_to_rgb groundtruth name).
std::string readDatasetInfo(const std::string& path, DatasetInfo& info);

}  // namespace kinect_vo
