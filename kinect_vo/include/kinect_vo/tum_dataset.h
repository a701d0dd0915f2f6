#pragma once
// Reading a TUM-format RGB-D directory (associations.txt, rgb/, depth/) with its dataset.yaml.

#include <string>
#include <vector>

#include "kinect_vo/depth_registration.h"
#include "kinect_vo/rgbd_frame.h"

namespace kinect_vo {

/// What dataset.yaml says about a sequence.
struct DatasetInfo {
  std::string name;
  /// Intrinsics from dataset.yaml: the colour camera's when depth is registered, else the depth camera's.
  CameraModel camera;
  DepthEncoding depth;
  bool depth_registered_to_rgb = true;
  std::string groundtruth;   ///< file name of the ground truth inside the directory, may be empty
  /// dataset.yaml `depth_to_rgb: {scale, shift_u, shift_v}` for unregistered depth, if given.
  bool has_depth_to_rgb = false;
  DepthToColourMapping depth_to_rgb;
};

/// What to do with depth that is not registered to colour.
enum class RegistrationMode {
  kAuto,  ///< use dataset.yaml's depth_to_rgb, else estimate it from the frames
  kOff,   ///< treat depth as registered anyway (what most RGB-D odometry does)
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
  /// For unregistered depth (see RegistrationMode) frames come out registered to colour, with the colour
  /// camera's focal length derived from the mapping's scale.
  std::string open(const std::string& dir, RegistrationMode mode = RegistrationMode::kAuto);

  std::size_t size() const { return entries_.size(); }
  const DatasetInfo& info() const { return info_; }
  const std::vector<DatasetEntry>& entries() const { return entries_; }
  int skippedLines() const { return skipped_lines_; }
  const std::string& directory() const { return dir_; }
  /// True when load() resamples depth onto the colour grid.
  bool registersDepth() const { return registrar_.configured(); }
  const DepthToColourMapping& registration() const { return registrar_.mapping(); }
  /// How the registration was decided, for logs (empty when depth came registered).
  const std::string& registrationNote() const { return registration_note_; }

  /// Decodes frame `index` into `frame` (stamp = the RGB stamp). Returns an empty string on success, else
  /// the reason (unreadable, truncated or missing file, unsupported depth encoding); `frame` is then unusable.
  std::string load(std::size_t index, RgbdFrame& frame) const;

 private:
  std::string dir_;
  DatasetInfo info_;
  std::vector<DatasetEntry> entries_;
  int skipped_lines_ = 0;
  DepthRegistrar registrar_;
  std::string registration_note_;
  CameraModel colour_camera_;  // what frames carry: the colour camera's intrinsics
  // Decodes without registration (used by the estimation itself).
  std::string loadRaw(std::size_t index, RgbdFrame& frame) const;
};

/// Parses a dataset.yaml file (schema of the shared data: fx fy cx cy width height distortion depth_scale
/// depth_invalid (a number or a list) depth_registered_to_rgb groundtruth name).
std::string readDatasetInfo(const std::string& path, DatasetInfo& info);

}  // namespace kinect_vo
