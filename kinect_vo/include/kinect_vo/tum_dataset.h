#pragma once
// The package's one TUM-format module: reading a TUM-format RGB-D directory (dataset.yaml, associations.txt,
// rgb/, depth/, odometry.txt), writing one (TumDatasetWriter, what the recorder records) and writing a
// trajectory (formatTumTrajectory). ROS-free.

#include <deque>
#include <fstream>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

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
  std::string groundtruth;  ///< file name of the ground truth inside the directory, may be empty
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

/// One line of a dataset's odometry.txt: the base's planar pose.
struct BaseOdometry {
  double stamp = 0.0;  ///< [s]
  double x = 0.0;      ///< [m]
  double y = 0.0;      ///< [m]
  double theta = 0.0;  ///< [rad]
};

/// The latest stamp a dataset may carry [s]: ros::Time holds unsigned 32-bit seconds, and a player adds
/// loops and offsets on top, so stamps stay well below (year 2096).
constexpr double kMaxDatasetStamp = 4.0e9;

/// Whether `path` is relative, has no '..' component and no control character (a lexical check: a dataset
/// whose rgb/ folder is a symlink is fine, a line naming ../../etc/passwd is not).
bool isSafeRelativePath(const std::string& path);

/// Parses associations.txt ("t_rgb rgb_file t_depth depth_file" per line, '#' comments). Lines that are
/// malformed, have a negative, non-finite or absurd stamp, or an image path that is absolute or contains
/// '..' are skipped; returns their count and the first one's reason in `first_problem`.
int parseAssociations(std::istream& in, std::vector<DatasetEntry>& entries, std::string& first_problem);

/// Parses odometry.txt ("t x y theta" per line, '#' comments), skipping malformed lines, stamps that are
/// negative, non-finite, absurd or go back in time, and non-finite or absurd poses; returns the count
/// skipped and the first reason.
int parseBaseOdometry(std::istream& in, std::vector<BaseOdometry>& poses, std::string& first_problem);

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
  /// Why the first skipped line was skipped ("line N: reason"); empty when none was.
  const std::string& firstSkipReason() const { return first_skip_reason_; }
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
  std::string first_skip_reason_;
  DepthRegistrar registrar_;
  std::string registration_note_;
  CameraModel colour_camera_;  // what frames carry: the colour camera's intrinsics
  // Decodes without registration (used by the estimation itself).
  std::string loadRaw(std::size_t index, RgbdFrame& frame) const;
};

/// Parses a dataset.yaml file (schema of the shared data: fx fy cx cy width height distortion depth_scale
/// depth_invalid (a number or a list) depth_registered_to_rgb groundtruth name).
/// Values are checked too: CameraModel::validate(), depth_scale positive and at most 1e6, depth_invalid
/// within 0..65535, finite depth_to_rgb shifts, a relative groundtruth path without '..'.
std::string readDatasetInfo(const std::string& path, DatasetInfo& info);

/// The same from the file's text; `path` only names it in messages.
std::string parseDatasetInfo(const std::string& text, const std::string& path, DatasetInfo& info);

/// dataset.yaml's text for `info` in the schema parseDatasetInfo reads (plus `frames`, which it ignores):
/// numbers in their shortest form that reads back to the same double, so parseDatasetInfo gives `info` back.
/// The name loses control characters, quotes and backslashes (it is written in double quotes);
/// groundtruth and depth_to_rgb are written only when set.
std::string formatDatasetInfo(const DatasetInfo& info, int frames);

/// The base's pose at `t` [s] from odometry in stamp order, interpolated between the two poses around `t`
/// (the heading the short way round). Nothing when the odometry is empty, `t` is more than `tolerance` [s]
/// before the first or after the last pose, or the poses around `t` are more than 2 `tolerance` apart (a
/// gap). The result's stamp is `t`.
std::optional<BaseOdometry> baseOdometryAt(const std::deque<BaseOdometry>& odometry, double t, double tolerance);

/// Writes a TUM-style RGB-D directory as the recorder records it: rgb/ and depth/ PNGs (16-bit millimetres),
/// rgb.txt, depth.txt, associations.txt, odometry.txt with the base pose per frame, and dataset.yaml
/// (formatDatasetInfo: depth_scale 1000, depth_invalid 0). TumDataset and parseBaseOdometry read it back.
/// Files are written through octomap_sink's SafeFiles (atomic, symlinks not followed).
class TumDatasetWriter {
 public:
  ~TumDatasetWriter();

  /// Creates `directory` (and rgb/, depth/) and the index files. Refuses a directory that already holds a
  /// dataset.yaml (no silent overwrite) or where an index file exists (a planted symlink included).
  /// false with `error` on failure.
  bool open(const std::string& directory, const std::string& name, std::string& error);
  bool isOpen() const { return open_; }

  /// The camera for dataset.yaml (colour intrinsics); depth_registered_to_rgb: depth pixels align with colour.
  /// Until it is set dataset.yaml carries only the image size of the first frame (and no focal length).
  void setCamera(const CameraModel& camera, bool depth_registered_to_rgb);

  /// Writes one frame. bgr: CV_8UC3 in OpenCV's BGR order; depth: CV_16UC1 [mm] or CV_32FC1 [m] (converted to
  /// mm; NaN, inf, <= 0 and beyond 65.535 m become 0 = invalid); stamps [s] that a dataset may carry (see
  /// kMaxDatasetStamp); `base` is the base's pose at t_rgb (finite; its stamp is not used, odometry.txt pairs
  /// the pose with t_rgb). Images are written to disk, not kept. false with `error`, and nothing is indexed.
  bool addFrame(double t_rgb, const cv::Mat& bgr, double t_depth, const cv::Mat& depth, const BaseOdometry& base,
                std::string& error);

  /// Rewrites dataset.yaml with the frame count (also done after every frame, so a killed recorder still
  /// leaves a readable dataset) and closes the index files.
  void close();

  int frames() const { return frames_; }
  const std::string& directory() const { return directory_; }

  /// Depth PNG units per metre (16-bit millimetres) [1/m].
  static constexpr double kDepthScale = 1000.0;

 private:
  bool writeYaml(std::string& error) const;

  bool open_ = false;
  std::string directory_;
  DatasetInfo info_;
  bool have_camera_ = false;  // setCamera was called (else dataset.yaml takes the first frame's size)
  int frames_ = 0;
  std::ofstream rgb_txt_, depth_txt_, associations_txt_, odometry_txt_;
};

/// One pose of a trajectory in the TUM format: a frame (e.g. the camera optical frame) in a fixed frame.
struct TumPose {
  double stamp = 0.0;                                               ///< [s]
  Eigen::Vector3d position = Eigen::Vector3d::Zero();               ///< [m]
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< unit
};

/// A trajectory as TUM text: "# <comment>" (control characters removed, so outside text such as a frame id
/// cannot start a line of its own), then "t tx ty tz qx qy qz qw" per pose, the stamp with 6 decimals and
/// the rest with 7. The one trajectory writer of the package (offline runner and pose estimator nodelet).
std::string formatTumTrajectory(const std::string& comment, const std::vector<TumPose>& poses);

}  // namespace kinect_vo
