#pragma once
// The package's one place between ROS messages and octomap_sink core types. Nothing here keeps
// state or talks to a master; the nodelet does the wiring.

#include <octomap_sink/keyframe_map.h>
#include <octomap_sink/occupancy_map.h>

#include <geometry_msgs/Pose.h>
#include <kinect_vo_msgs/KeyframeGraph.h>
#include <kinect_vo_msgs/Octomap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/ColorRGBA.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>

#include <cstddef>
#include <string>
#include <vector>

namespace octomap_sink::convert {
/// A frame id as tf2 wants it: without leading '/' (tf1's global prefix; tf2 ids are relative).
/// Every frame id from a parameter or a message goes through it. "/odom" -> "odom"; "/" -> "".
std::string normaliseFrameId(const std::string& frame_id);

/// The x, y, z floats of a PointCloud2, seen in place: what OccupancyMap::insertCloud() takes.
/// Hand-written because copying costs more than the insertion: on 640x480 TUM fr1 frames at 0.10 m
/// (octomap_sink_benchmark --input, CPU per frame, median of 80) the view plus insertion takes 2.5 ms,
/// copying x y z out with sensor_msgs' PointCloud2ConstIterator first 5.5 ms, pcl::fromROSMsg into a
/// pcl::PointCloud<PointXYZ> 11.1 ms; the map server gets 30 such clouds a second.
struct CloudView {
  const float* xyz = nullptr;     ///< x of the first point, inside the message's data (not a copy)
  std::size_t count = 0;          ///< points [-], width x height
  std::size_t stride_floats = 0;  ///< point_step / 4 [-]
};

/// Points `view` at the x, y, z of `cloud` without copying; valid while `cloud` lives and is not
/// changed. The cloud must have float32 fields x, y, z (count 1) at consecutive offsets (x + 4,
/// x + 8), a point_step that is a multiple of 4 holding them, rows without padding (row_step =
/// width x point_step), the host's byte order, and data of at least height x row_step bytes; all
/// of it is checked in 64-bit arithmetic, so no offset or step near 2^32 wraps into a valid-looking
/// one. Returns an empty string when it does, else the reason; then `view` is untouched. NaN points
/// are left in: insertCloud skips them.
std::string viewXyz(const sensor_msgs::PointCloud2& cloud, CloudView& view);

/// How far a pose's quaternion norm may be from 1 [-] and still be taken (and normalised).
constexpr double kQuaternionNormTolerance = 0.01;

/// Pose message [m, quaternion] -> isometry. A non-finite value or a quaternion whose norm is more
/// than kQuaternionNormTolerance from 1 is refused; within it the quaternion is normalised. Returns
/// an empty string on success, else the reason; then `pose` is untouched. Whether the position lies
/// inside the map is OccupancyMap::checkSensorPose's question.
std::string toIsometry(const geometry_msgs::Pose& msg, Eigen::Isometry3d& pose);

/// KeyframeGraph message -> the core's KeyframePoses: revision, ids, stamps, every pose and the correction through
/// toIsometry() (the same conversion, and so the same bits, as a vo/camera_pose and the offline runner's
/// kinect_vo::throughPoseMessage), then checkKeyframePoses(). Returns an empty string on success, else the reason
/// (array lengths disagree, a pose toIsometry refuses, ids not strictly ascending, ...); then `graph` is untouched.
std::string toKeyframePoses(const kinect_vo_msgs::KeyframeGraph& msg, KeyframePoses& graph);

/// Octomap message of the map: binary (occupancy bits only, OccupancyMap::toBinaryBytes()) or
/// full (log-odds, toFullBytes()), id OccupancyMap::kTreeId, the map's resolution [m]. The
/// serialised bytes are moved into the message, not copied again. New message, for publishing
/// without a copy.
kinect_vo_msgs::OctomapPtr toOctomapMsg(const OccupancyMap& map, bool binary, const std_msgs::Header& header);

/// OccupancyGrid of a projected grid: resolution [m/cell], origin at the outer corner of cell
/// (0, 0) at height `origin_z` [m] with no rotation, cells -1 / 0 / 100 row-major, row = y. The
/// cells are moved out of `grid` (it is left without cells). New message.
nav_msgs::OccupancyGridPtr toOccupancyGrid(ProjectedGrid&& grid, const std_msgs::Header& header, double origin_z = 0.0);

/// Colour of a cube at height `z` [m] on a ramp from blue at `min_z` to red at `max_z` [m]
/// (blue, cyan, green, yellow, red); heights outside are clamped. Opaque.
std_msgs::ColorRGBA heightColour(double z, double min_z, double max_z);

/// One CUBE_LIST marker per tree depth (id = depth, namespace `ns`): cubes of that depth's edge
/// [m] at the occupied centres, each coloured by its height between the lowest and highest
/// occupied centre. A depth without cells gets a DELETE marker, so an rviz display drops what
/// an earlier array drew there. New message.
visualization_msgs::MarkerArrayPtr toMarkerArray(const std::vector<OccupiedCells>& by_depth,
                                                 const std_msgs::Header& header,
                                                 const std::string& ns = "occupied_cells");

}  // namespace octomap_sink::convert
