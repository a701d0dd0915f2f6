// The map server's latched outputs: octomap_binary, octomap_full, occupied_cells_vis_array and projected_map.
// An output is built only when it has subscribers and is older than the map (or, for the projected map, than
// its height window); building happens under the caller's read lock, publishing (by shared pointer: no copy
// inside the manager) after it is released.
#pragma once

#include <cstdint>
#include <string>

#include <kinect_vo_msgs/Octomap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include "octomap_sink/occupancy_map.h"

namespace octomap_sink {
class MapOutputs {
 public:
  /// What build() made for one publication.
  struct Built {
    kinect_vo_msgs::OctomapPtr binary, full;
    visualization_msgs::MarkerArrayPtr markers;
    nav_msgs::OccupancyGridPtr grid;
    std::uint64_t revision = 0, window = 0;
    std::string grid_problem;  ///< why the projected map is empty, if it is
  };

  explicit MapOutputs(ros::NodeHandle& nh);

  /// Builds the outputs that are wanted for the map at `revision` (call with the map read-locked).
  Built build(const OccupancyMap& map, std::uint64_t revision, std::uint64_t window, double min_z, double max_z,
              const std_msgs::Header& header) const;
  /// Publishes what build() made and remembers what each output now shows. One thread only.
  void publish(const Built& built);

  std::string topics() const;

 private:
  enum Output { kBinary, kFull, kMarkers, kGrid, kOutputCount };
  bool wanted(int output, std::uint64_t revision, std::uint64_t window) const;

  ros::Publisher publishers_[kOutputCount];
  std::uint64_t published_revision_[kOutputCount] = {};
  std::uint64_t published_window_ = 0;
};
}  // namespace octomap_sink
