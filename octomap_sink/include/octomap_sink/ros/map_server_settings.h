// The MapServer nodelet's parameters (config/map_server.yaml documents each with type, unit and default), read
// from its private namespace and checked in one place.
#pragma once

#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "octomap_sink/keyframe_map.h"
#include "octomap_sink/map_params.h"

namespace octomap_sink {
struct MapServerSettings {
  MapParams map;
  KeyframeStoreParams keyframes;  ///< keyframes/voxel, keyframes/max_points, keyframes/ring_seconds
  bool rebuild = true;            ///< rebuild/enabled: rebuild in the background when the keyframe graph's poses move
  /// Fixed frame of the poses (vo/camera_pose, the keyframe graph's fixed_frame); the map's frame until a keyframe
  /// graph arrives, then the graph's header.frame_id.
  std::string frame_id = "odom";
  std::string sensor_frame_id;   ///< frame the clouds must be in; empty: any
  double publish_period = 1.0;   ///< [s] between publications of outdated outputs
  int queue_size = 5;            ///< [-] subscriber and ExactTime queue
  double projected_min_z = 0.1;  ///< [m] projected_map's height window
  double projected_max_z = 2.0;  ///< [m]
  bool debug_addresses = false;
  std::string map_file;          ///< loaded at start; empty: none ("~/" expanded)
  std::string save_on_shutdown;  ///< .bt or .ot inside output_directory; empty: off
  std::string output_directory;  ///< save_map and save_on_shutdown write only inside it
};

/// Reads every parameter. A value that is out of range falls back to its default with a line in `warnings`;
/// invalid map parameters fall back together (all of them) with a line in `errors`.
MapServerSettings loadMapServerSettings(const ros::NodeHandle& pnh, std::vector<std::string>& warnings,
                                        std::vector<std::string>& errors);

/// "~/x" -> "$HOME/x"; other paths unchanged (relative ones resolve against the manager's working directory,
/// ROS_HOME under roslaunch).
std::string expandHome(const std::string& path);

/// One line for the log.
std::string describe(const MapServerSettings& settings);
}  // namespace octomap_sink
