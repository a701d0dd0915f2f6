#include "octomap_sink/ros/map_outputs.h"

#include "octomap_sink/ros/conversions.h"

namespace octomap_sink {
MapOutputs::MapOutputs(ros::NodeHandle& nh) {
  publishers_[kBinary] = nh.advertise<kinect_vo_msgs::Octomap>("octomap_binary", 1, true);
  publishers_[kFull] = nh.advertise<kinect_vo_msgs::Octomap>("octomap_full", 1, true);
  publishers_[kMarkers] = nh.advertise<visualization_msgs::MarkerArray>("occupied_cells_vis_array", 1, true);
  publishers_[kGrid] = nh.advertise<nav_msgs::OccupancyGrid>("projected_map", 1, true);
}

std::string MapOutputs::topics() const {
  std::string topics;
  for (const ros::Publisher& p : publishers_) topics += (topics.empty() ? "" : ", ") + p.getTopic();
  return topics;
}

bool MapOutputs::wanted(int output, std::uint64_t revision, std::uint64_t window) const {
  if (publishers_[output].getNumSubscribers() == 0) return false;
  return published_revision_[output] != revision || (output == kGrid && published_window_ != window);
}

MapOutputs::Built MapOutputs::build(const OccupancyMap& map, std::uint64_t revision, std::uint64_t window, double min_z,
                                    double max_z, const std_msgs::Header& header) const {
  Built built;
  built.revision = revision;
  built.window = window;
  if (wanted(kBinary, revision, window)) built.binary = convert::toOctomapMsg(map, true, header);
  if (wanted(kFull, revision, window)) built.full = convert::toOctomapMsg(map, false, header);
  if (wanted(kMarkers, revision, window)) built.markers = convert::toMarkerArray(map.occupiedCellsByDepth(), header);
  if (wanted(kGrid, revision, window)) {
    ProjectedGrid projected = map.projectedMap(min_z, max_z);
    built.grid_problem = projected.problem;
    built.grid = convert::toOccupancyGrid(std::move(projected), header);
  }
  return built;
}

void MapOutputs::publish(const Built& built) {
  if (built.binary) {
    publishers_[kBinary].publish(built.binary);
    published_revision_[kBinary] = built.revision;
  }
  if (built.full) {
    publishers_[kFull].publish(built.full);
    published_revision_[kFull] = built.revision;
  }
  if (built.markers) {
    publishers_[kMarkers].publish(built.markers);
    published_revision_[kMarkers] = built.revision;
  }
  if (built.grid) {
    publishers_[kGrid].publish(built.grid);
    published_revision_[kGrid] = built.revision;
    published_window_ = built.window;
  }
}
}  // namespace octomap_sink
