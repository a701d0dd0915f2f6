#pragma once
// Saving and loading the landmark map (positions as PCD, descriptors beside them), writing files atomically,
// and turning a loaded map back into something the pose estimator can start from.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <octomap_sink/safe_files.h>
#include <opencv2/core.hpp>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_map.h"

namespace kinect_vo {

/// A landmark map as it is stored: index i is the same landmark in every member.
struct SavedLandmarks {
  std::vector<Eigen::Vector3f> positions;  ///< landmark positions in the frame the file was saved in [m]
  std::vector<int> observations;           ///< observations merged into each position [-]
  cv::Mat descriptors;                     ///< one row per landmark, CV_8U

  std::size_t size() const { return positions.size(); }
};

/// Copies the landmarks of `map` (positions in its world frame) into `out`, expressed in the frame
/// `target_T_world` maps the world frame into [m]. Copies the descriptors.
void collectLandmarks(const LandmarkMap& map, const Eigen::Isometry3d& target_T_world, SavedLandmarks& out);

/// The descriptor file that belongs to a landmark PCD: "<path without .pcd>.desc".
std::string descriptorPathFor(const std::string& pcd_path);

/// Writes `landmarks` as a PCD v0.7 file at `pcd_path` (fields x y z [m] float, observations uint32; DATA binary
/// or ascii; the header from PCL's PCDWriter, so PCL's tools read it) and its descriptors at
/// descriptorPathFor(pcd_path) (a text line "KINECT_VO_DESCRIPTORS 2 <rows> <cols> <save id>" followed by rows x cols
/// raw bytes). The PCD header carries the same save id in a comment
/// ("# kinect_vo_save_id <id>"), so loadLandmarks refuses a .pcd and a .desc of different saves. Both files go
/// through octomap_sink::writeFilesAtomically: both temporaries are written and flushed before either is
/// renamed (a failure replaces neither), then the descriptors are renamed, then the positions. A crash between
/// the two renames leaves new descriptors beside old positions: the ids differ and the pair is refused with the
/// reason, never loaded mismatched. Returns an empty string on success, else why not.
std::string saveLandmarks(const std::string& pcd_path, const SavedLandmarks& landmarks, bool binary = true);

/// Reads what saveLandmarks wrote (binary or ascii PCD with x y z first; observations optional, 1 if absent;
/// also the id-less version 1 descriptor files of earlier saves). Returns an empty string on success, else why
/// not (`out` is then untouched).
std::string loadLandmarks(const std::string& pcd_path, SavedLandmarks& out);

/// loadLandmarks on the two files' bytes (what the fuzzer drives). Every count and size is checked with 64-bit
/// arithmetic against the bytes there are before anything is allocated, and only then PCL's PCDReader reads the
/// header and a binary body (header keys other than PCD v0.7's, a key given twice, COUNT other than 1 and
/// binary_compressed data are refused); positions must be finite; `source` names the pair in messages.
std::string parseLandmarks(const std::string& pcd_bytes, const std::string& desc_bytes, const std::string& source,
                           SavedLandmarks& out);

/// A front-end result that carries the saved landmarks as if one frame had observed them from the origin
/// of the frame they were saved in. Handing it to a fresh PoseEstimator first makes that estimator's world
/// frame the saved map's frame, so the next real frames are matched against the saved landmarks.
/// Copies positions and descriptors; keypoints are placeholders (octave 0) at the pinhole projection.
void seedFrameFromLandmarks(const SavedLandmarks& landmarks, const CameraModel& camera, double stamp,
                            FrameFeatures& out);

/// The project's one atomic writer (octomap_sink/safe_files.h), also under this namespace for kinect_vo's callers.
using octomap_sink::writeFileAtomically;

}  // namespace kinect_vo
