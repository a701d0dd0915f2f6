#pragma once
// Reads the visual odometry configuration from a nodelet's private parameters.

#include <string>

#include <octomap_sink/SafeFiles.h>
#include <ros/node_handle.h>

#include "kinect_vo/vo_config.h"

namespace kinect_vo {

/// Builds `config` from the private parameters of `pnh`: `config` (a named configuration, "default" or
/// "thesis", or the path of a YAML file in loadVoConfig's schema; default "default"), then the overrides
/// that exist among mask/min_depth, mask/max_depth, contrast/clahe, contrast/clip_limit,
/// features/max_features, features/orb_fast_threshold, matching/max_distance, ransac/inlier_threshold,
/// ransac/min_iterations, ransac/max_iterations, ransac/min_inliers, ransac/seed, gate/enabled,
/// gate/translation, gate/rotation_deg (units as in config/nodelets.yaml). Returns an empty string on success,
/// else why not (`config` is then untouched).
std::string readVoConfig(const ros::NodeHandle& pnh, VoConfig& config);

/// The default of the `output_directory` parameter, the same for every save service (octomap_sink/SafeFiles.h).
using octomap_sink::defaultOutputDirectory;

/// Creates `path` and its missing parents (mode 0755); empty on success or if it is a directory already,
/// else the reason.
std::string makeDirectories(const std::string& path);

/// "off", "on" or "auto".
const char* claheModeName(ClaheMode mode);

}  // namespace kinect_vo
