#pragma once

#include <octomap_sink/map_params.h>

#include <Eigen/Geometry>
#include <octomap/OcTree.h>
#include <octomap/Pointcloud.h>

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

namespace octomap_sink {
/// What insertCloud() did with one cloud. Counts are of points [-].
struct InsertStats {
  std::size_t points_in = 0;          ///< points handed in
  std::size_t skipped_invalid = 0;    ///< NaN/Inf coordinate, zero depth, or outside the map's key range
  std::size_t skipped_too_close = 0;  ///< range below MapParams::min_range
  std::size_t points_inserted = 0;    ///< rays cast, i.e. points left after downsampling
  std::size_t rays_truncated = 0;     ///< of points_inserted, longer than MapParams::max_range
};

/// Leaf counts of the (pruned) tree. A pruned leaf stands for up to 8^k equal voxels, so these
/// are node counts, not voxel counts.
struct LeafCounts {
  std::size_t occupied = 0;
  std::size_t free = 0;
  /// Full-resolution voxels the occupied leaves stand for (a leaf k levels above the bottom
  /// counts 8^k) [-].
  std::size_t occupied_voxels = 0;
};

/// A 2D occupancy grid in the map's x-y plane, laid out as nav_msgs/OccupancyGrid expects.
struct ProjectedGrid {
  static constexpr std::int8_t kUnknown = -1;
  static constexpr std::int8_t kFree = 0;
  static constexpr std::int8_t kOccupied = 100;

  double resolution = 0.0;   ///< cell edge [m/cell], equal to the map resolution
  double origin_x = 0.0;     ///< x of the outer corner of cell (0, 0) [m], map frame
  double origin_y = 0.0;     ///< y of the outer corner of cell (0, 0) [m], map frame
  std::uint32_t width = 0;   ///< cells along x [cells]
  std::uint32_t height = 0;  ///< cells along y [cells]
  /// Row-major, row = y index: cells[y * width + x]; kUnknown, kFree or kOccupied.
  std::vector<std::int8_t> cells;
  /// Why the grid is empty although voxels lie in the window (more than the cell limit); else empty.
  std::string problem;

  std::int8_t at(std::uint32_t x, std::uint32_t y) const { return cells[std::size_t(y) * width + x]; }
};

/// Occupied leaves of one tree depth: all of them are cubes of the same edge, which is what one
/// rviz CUBE_LIST marker needs.
struct OccupiedCells {
  unsigned depth = 0;                    ///< tree depth [-], 16 = full resolution
  double size = 0.0;                     ///< cube edge [m]
  std::vector<Eigen::Vector3f> centres;  ///< cube centres [m], map frame
};

/// Probabilistic 3D occupancy map (an OctoMap OcTree) fed with depth-camera clouds.
///
/// The map frame is z up (REP-103); the caller turns optical-frame poses into that frame.
/// Not thread-safe: one writer at a time, and no reads during a write.
class OccupancyMap {
 public:
  /// Identifier of the tree type, as the Octomap message's `id` field carries it.
  static constexpr const char* kTreeId = "OcTree";

  /// Full-resolution depth of the tree [-].
  static constexpr unsigned kMaxDepth = 16;

  /// Empty map. Throws std::invalid_argument when params.validate() is not empty.
  explicit OccupancyMap(const MapParams& params = MapParams());

  /// Deep copies: every node of the tree is copied.
  OccupancyMap(const OccupancyMap& other);
  OccupancyMap& operator=(const OccupancyMap& other);
  OccupancyMap(OccupancyMap&&) noexcept;
  OccupancyMap& operator=(OccupancyMap&&) noexcept;
  ~OccupancyMap();

  /// Ray-casts one cloud into the map from the sensor origin.
  ///
  /// @param xyz             first point's x [m]; each point is x, y, z floats in the sensor
  ///                        frame, an optical frame (z = depth). Read only, not kept.
  /// @param count           number of points [-]
  /// @param stride_floats   floats from one point to the next [-], >= 3 (4 for PCL's PointXYZ,
  ///                        8 for sensor_msgs/PointCloud2 xyz+rgb with padding)
  /// @param world_T_sensor  pose of the sensor in the map frame [m, rad]
  ///
  /// Points with a non-finite coordinate or z == 0 (depth 0, how converters mark no return) are
  /// skipped, as are points nearer than min_range. With params().downsample one point per map
  /// voxel is kept, the first one seen; the grid is the map's own, so no two rays end in one
  /// voxel. The first point rather than the centroid: it needs one hash look-up and no second
  /// pass, and with discretize on OctoMap snaps the end point to the voxel centre anyway (so the
  /// centre is what is handed over). Rays longer than max_range mark free space up to max_range
  /// and no hit. Costs ~2 ms for a 640x480 Kinect cloud at 0.10 m (octomap_sink_benchmark).
  /// Points outside the map's extent (see checkSensorPose) count as invalid, so a ray of 1e30 m is
  /// never cast, and with max_range > 0 no ray is longer than max_range.
  /// Throws std::invalid_argument for a null cloud with count > 0, a stride below 3, or a pose
  /// checkSensorPose() refuses; then the map is unchanged.
  InsertStats insertCloud(const float* xyz, std::size_t count, std::size_t stride_floats,
                          const Eigen::Isometry3d& world_T_sensor);

  /// Empty when insertCloud() can take `world_T_sensor`, else the reason: every value finite, the
  /// linear part a rotation (orthonormal within 1e-3, determinant +1), and the origin at least one
  /// voxel inside the map's extent, |x|, |y|, |z| < 32767 x resolution (OctoMap's 16-bit keys;
  /// 3276.7 m at 0.10 m). Outside it OctoMap can cast no ray and logs a warning per point.
  std::string checkSensorPose(const Eigen::Isometry3d& world_T_sensor) const;

  /// Half the edge of the cube the map can hold, centred on the origin [m].
  double extent() const;

  /// Forgets everything; parameters are kept.
  void reset();

  /// Changes the sensor model for the clouds inserted from now on; voxels already in the map keep
  /// their log-odds. Returns an empty string on success, else the reason (same checks as
  /// MapParams::validate()); on failure nothing changes.
  std::string setProbabilities(double prob_hit, double prob_miss);

  // ---- queries ----------------------------------------------------------------------------

  const MapParams& params() const { return params_; }
  double resolution() const;

  /// Occupied and free leaves of the pruned tree [-], and the occupied voxels they cover. Walks
  /// the tree: O(leaves).
  LeafCounts leafCounts() const;

  /// Heap memory the tree uses [bytes] (OctoMap's estimate).
  std::size_t memoryUsage() const;

  /// Smallest axis-aligned box around all occupied voxels [m], map frame (voxel faces, not
  /// centres). Empty (isEmpty()) when nothing is occupied. Walks the tree: O(leaves).
  Eigen::AlignedBox3d occupiedBounds() const;

  /// 2D grid of the occupied voxels whose centre z lies in [min_z, max_z] [m], so floor and
  /// ceiling can be left out. A cell is kOccupied when any such voxel projects into it, kFree
  /// when only free ones do, kUnknown otherwise. The grid spans the x-y extent of all known
  /// voxels in the window; empty (width 0) when there are none. Returns a new grid (copy).
  /// A grid of more than `max_cells` cells is not built (empty, with `problem` set): two voxels
  /// at opposite ends of the map's extent would otherwise ask for 65536 x 65536 cells (4 GiB).
  ProjectedGrid projectedMap(double min_z, double max_z, std::uint64_t max_cells = kMaxProjectedCells) const;

  /// Default cell limit of projectedMap() [cells]: 2^24, 16 MiB, a 409 m square at 0.10 m (a
  /// building; beyond it the grid would take longer to fill than a publish period allows).
  static constexpr std::uint64_t kMaxProjectedCells = std::uint64_t(1) << 24;

  /// Occupied leaves grouped by depth, for depth 0..max_depth (entry i has depth i; most are
  /// empty). With max_depth < 16 the tree is read as if cut at that depth: a coarse cube is
  /// occupied when any voxel inside it is. Returns new vectors (copy). Throws
  /// std::invalid_argument outside 1..16.
  std::vector<OccupiedCells> occupiedCellsByDepth(unsigned max_depth = kMaxDepth) const;

  /// Copy of the map cut at tree_depth (1..16; 16 = full resolution, each level up doubles the
  /// cube edge): a cut node keeps the highest log-odds below it, so it is occupied when any
  /// voxel below it is, and unknown space inside it takes its state. For progressive transfer,
  /// coarse first. Throws std::invalid_argument outside 1..16.
  OccupancyMap coarserCopy(unsigned tree_depth) const;

  /// The underlying OctoMap tree (read only), e.g. to iterate it in a ROS layer.
  const octomap::OcTree& tree() const { return *tree_; }

  // ---- serialisation (occupancy_map_io.cpp) -------------------------------------------------
  // Byte vectors are int8 so they can be moved straight into an Octomap message's data.

  /// Writes the payload of a binary Octomap message (OctoMap's writeBinaryData: one occupied/free
  /// bit pair per node, no file header). True when the stream took it.
  bool writeBinary(std::ostream& out) const;
  /// writeBinary() into a new byte vector; id kTreeId, resolution() go beside it in the message.
  std::vector<std::int8_t> toBinaryBytes() const;
  /// Payload of a full Octomap message (OctoMap's writeData: log-odds per node, no file header).
  bool writeFull(std::ostream& out) const;
  std::vector<std::int8_t> toFullBytes() const;

  /// Replace the map by a binary / full message payload of the given resolution [m]. The
  /// probability settings of params() are kept; params().resolution becomes `resolution`.
  /// Returns an empty string on success, else the reason; on failure the map is unchanged.
  std::string fromBinaryBytes(const std::vector<std::int8_t>& bytes, double resolution);
  std::string fromFullBytes(const std::vector<std::int8_t>& bytes, double resolution);

  /// Write an OctoMap .bt (binary, max-likelihood) / .ot (full log-odds) file atomically: a
  /// temporary file in the same directory, flushed to disk, then renamed over `path`. Returns an
  /// empty string on success, else the reason (unwritable directory, disk full, ...); the map is
  /// never changed, and on failure `path` keeps its old content.
  std::string saveBt(const std::string& path) const;
  std::string saveOt(const std::string& path) const;

  /// Replace the map by a .bt or .ot file (chosen by extension). The file's resolution wins;
  /// the probability settings of params() are kept. Returns an empty string on success, else the
  /// reason; on failure the map is unchanged.
  std::string load(const std::string& path);

 private:
  /// Takes a freshly read tree, applies params_' probabilities and makes it the map.
  void adopt(std::unique_ptr<octomap::OcTree> tree);
  /// Empty tree with params_' probabilities.
  std::unique_ptr<octomap::OcTree> makeTree(double resolution) const;
  void applyProbabilities(octomap::OcTree& tree) const;

  MapParams params_;
  std::unique_ptr<octomap::OcTree> tree_;
  // Scratch buffers of insertCloud(), kept to avoid reallocating per frame.
  octomap::Pointcloud scan_;
  std::unordered_set<std::uint64_t> seen_voxels_;  // voxel keys packed x | y << 16 | z << 32
};

}  // namespace octomap_sink
