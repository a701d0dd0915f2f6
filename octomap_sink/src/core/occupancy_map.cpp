#include <octomap_sink/occupancy_map.h>

#include "tree_streams.h"
#include "voxel_keys.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace octomap_sink {
OccupancyMap::OccupancyMap(const MapParams& params) : params_(params) {
  const std::string why = params_.validate();
  if (!why.empty()) throw std::invalid_argument("octomap_sink::MapParams: " + why);
  tree_ = makeTree(params_.resolution);
}

OccupancyMap::OccupancyMap(const OccupancyMap& other)
    : params_(other.params_), tree_(std::make_unique<octomap::OcTree>(*other.tree_)) {}

OccupancyMap& OccupancyMap::operator=(const OccupancyMap& other) {
  if (this != &other) {
    params_ = other.params_;
    tree_ = std::make_unique<octomap::OcTree>(*other.tree_);
  }
  return *this;
}

OccupancyMap::OccupancyMap(OccupancyMap&&) noexcept = default;
OccupancyMap& OccupancyMap::operator=(OccupancyMap&&) noexcept = default;
OccupancyMap::~OccupancyMap() = default;

void OccupancyMap::applyProbabilities(octomap::OcTree& tree) const {
  tree.setProbHit(params_.prob_hit);
  tree.setProbMiss(params_.prob_miss);
  tree.setClampingThresMin(params_.clamping_thres_min);
  tree.setClampingThresMax(params_.clamping_thres_max);
}

std::unique_ptr<octomap::OcTree> OccupancyMap::makeTree(double resolution) const {
  auto tree = std::make_unique<octomap::OcTree>(resolution);
  // Before any read: readBinaryData gives every leaf the clamped log-odds of its state.
  applyProbabilities(*tree);
  return tree;
}

void OccupancyMap::adopt(std::unique_ptr<octomap::OcTree> tree) {
  applyProbabilities(*tree);  // a .ot file brings its own tree
  params_.resolution = tree->getResolution();
  tree_ = std::move(tree);
}

InsertStats OccupancyMap::insertCloud(const float* xyz, std::size_t count, std::size_t stride_floats,
                                      const Eigen::Isometry3d& world_T_sensor) {
  InsertStats stats;
  stats.points_in = count;
  if (count == 0) return stats;
  if (xyz == nullptr || stride_floats < 3)
    throw std::invalid_argument("OccupancyMap::insertCloud: null cloud or stride below 3 floats");
  const std::string bad_pose = checkSensorPose(world_T_sensor);
  if (!bad_pose.empty()) throw std::invalid_argument("OccupancyMap::insertCloud: " + bad_pose);

  // Single precision is what OctoMap stores points in, and it doubles the width of the key pass.
  const Eigen::Matrix3f rotation = world_T_sensor.linear().cast<float>();
  const Eigen::Vector3f origin = world_T_sensor.translation().cast<float>();
  const float min_range_sq = float(params_.min_range * params_.min_range);
  const bool limited = params_.max_range > 0.0;
  const float max_range_sq =
      limited ? float(params_.max_range * params_.max_range) : std::numeric_limits<float>::infinity();
  const double resolution = tree_->getResolution();
  // Downsampling is this function's own voxel filter (the first point of each map voxel, keyed by the
  // vectorised pass below) rather than pcl::VoxelGrid: measured with octomap_sink_benchmark --pcl-voxel-grid
  // on 40 TUM fr1 640x480 frames at 0.10 m (ground-truth poses, 80 insertions), VoxelGrid in the map frame
  // plus insertion cost 14-15 ms CPU per frame median against 2.0-2.1 ms for this path, for the same map
  // bytes with discretize on (4036 occupied, 7458 free leaves either way); with discretize off its
  // centroids give other rays (3979 / 6760 leaves against 3961 / 6839). It stays here, in the ROS-free core, so that
  // the map server and the offline runner's map stage filter alike.
  const bool downsample = params_.downsample;
  // With discretize on, OctoMap moves every end point to its voxel centre anyway; handing it the
  // centre of the voxel we keyed makes both agree on the voxel even for a point on a face.
  const bool send_centres = downsample && params_.discretize;

  using detail::kNoKey;
  using detail::kVoxelBlock;
  detail::VoxelKeyPass pass;
  const float inv_resolution = float(1.0 / resolution);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pass.scale[r][c] = rotation(r, c) * inv_resolution;
    pass.offset[r] = origin[r] * inv_resolution;
  }
  pass.min_range_sq = min_range_sq;

  scan_.clear();
  scan_.reserve(downsample ? std::min<std::size_t>(count, 65536) : count);
  seen_voxels_.clear();
  // Points of one image row mostly share a voxel (a Kinect pixel is ~4 mm wide at 2 m), so the
  // previous key answers most look-ups without touching the hash set. Only set when downsampling.
  std::uint64_t last_key = kNoKey;

  std::uint64_t keys[kVoxelBlock];
  detail::VoxelKeyPass::Rejected rejected;
  for (std::size_t first = 0; first < count; first += kVoxelBlock) {
    const std::size_t n = std::min(kVoxelBlock, count - first);
    const float* block = xyz + first * stride_floats;
    pass.run(block, stride_floats, n, keys, rejected);
    for (std::size_t j = 0; j < n; ++j) {
      const std::uint64_t key = keys[j];
      // The common case first: same voxel as the previous point. Rejected points are counted by the pass.
      if (key == last_key || key == kNoKey) continue;
      if (downsample) {
        last_key = key;
        if (!seen_voxels_.insert(key).second) continue;
      }
      const float* p = block + j * stride_floats;
      const Eigen::Vector3f s(p[0], p[1], p[2]);
      if (s.squaredNorm() > max_range_sq) ++stats.rays_truncated;
      if (send_centres) {
        auto centre = [&](unsigned shift) {
          return float((int((key >> shift) & 0xffff) - detail::kKeyOffset + 0.5) * resolution);
        };
        scan_.push_back(centre(0), centre(16), centre(32));
      } else {
        const Eigen::Vector3f w = rotation * s + origin;
        scan_.push_back(w.x(), w.y(), w.z());
      }
    }
  }
  stats.skipped_invalid = rejected.invalid;
  stats.skipped_too_close = rejected.too_near;
  stats.points_inserted = scan_.size();

  // lazy_eval off: inner nodes stay up to date (queries and coarse reads rely on it) and the tree
  // is pruned as it goes.
  tree_->insertPointCloud(scan_, octomap::point3d(origin.x(), origin.y(), origin.z()),
                          limited ? params_.max_range : -1.0, /*lazy_eval=*/false, params_.discretize);
  return stats;
}

double OccupancyMap::extent() const { return double(detail::kKeyOffset) * tree_->getResolution(); }

std::string OccupancyMap::checkSensorPose(const Eigen::Isometry3d& world_T_sensor) const {
  const Eigen::Matrix4d& m = world_T_sensor.matrix();
  if (!m.allFinite()) return "the sensor pose has a non-finite value";
  const Eigen::Matrix3d r = world_T_sensor.linear();
  constexpr double kRotationTolerance = 1e-3;
  if (!(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), kRotationTolerance) ||
      std::abs(r.determinant() - 1.0) > kRotationTolerance)
    return "the sensor pose's rotation is not a rotation (not orthonormal, or a reflection)";
  const Eigen::Vector3d t = world_T_sensor.translation();
  // One voxel of margin: the origin's own key must exist, and float rounding must not push it out.
  const double limit = extent() - tree_->getResolution();
  if (t.cwiseAbs().maxCoeff() >= limit) {
    std::ostringstream why;
    why << "the sensor at (" << t.x() << ", " << t.y() << ", " << t.z() << ") m is outside the map's extent (+-"
        << limit << " m per axis at resolution " << tree_->getResolution() << " m)";
    return why.str();
  }
  return {};
}

void OccupancyMap::reset() { tree_->clear(); }

std::string OccupancyMap::setProbabilities(double prob_hit, double prob_miss) {
  MapParams changed = params_;
  changed.prob_hit = prob_hit;
  changed.prob_miss = prob_miss;
  std::string why = changed.validate();
  if (!why.empty()) return why;
  params_ = changed;
  applyProbabilities(*tree_);
  return {};
}

double OccupancyMap::resolution() const { return tree_->getResolution(); }

LeafCounts OccupancyMap::leafCounts() const {
  LeafCounts counts;
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (tree_->isNodeOccupied(*it)) {
      ++counts.occupied;
      counts.occupied_voxels += std::size_t(1) << (3 * (kMaxDepth - it.getDepth()));
    } else {
      ++counts.free;
    }
  }
  return counts;
}

std::size_t OccupancyMap::memoryUsage() const { return tree_->memoryUsage(); }

Eigen::AlignedBox3d OccupancyMap::occupiedBounds() const {
  Eigen::AlignedBox3d box;  // default-constructed Eigen boxes are empty
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    if (!tree_->isNodeOccupied(*it)) continue;
    const double half = it.getSize() / 2.0;
    const Eigen::Vector3d centre(it.getX(), it.getY(), it.getZ());
    box.extend(centre - Eigen::Vector3d::Constant(half));
    box.extend(centre + Eigen::Vector3d::Constant(half));
  }
  return box;
}

ProjectedGrid OccupancyMap::projectedMap(double min_z, double max_z, std::uint64_t max_cells) const {
  ProjectedGrid grid;
  grid.resolution = tree_->getResolution();
  const double res = grid.resolution;

  // A pruned leaf stands for n^3 full-resolution voxels; it takes part when the centre of one of
  // its voxel layers lies in the window, and then covers n x n cells.
  struct Footprint {
    unsigned x0, y0, n;
    bool occupied;
  };
  std::vector<Footprint> footprints;
  unsigned min_x = ~0u, min_y = ~0u, max_x = 0, max_y = 0;
  constexpr double kEps = 1e-9;  // so a centre exactly on a window edge counts as inside
  for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey corner = it.getIndexKey();
    const unsigned n = 1u << (kMaxDepth - it.getDepth());
    const double z0 = tree_->keyToCoord(corner[2]);  // centre of the lowest voxel layer
    const double first = std::max(0.0, std::ceil((min_z - z0) / res - kEps));
    if (first >= n || z0 + first * res > max_z + kEps) continue;
    footprints.push_back({corner[0], corner[1], n, tree_->isNodeOccupied(*it)});
    min_x = std::min(min_x, unsigned(corner[0]));
    min_y = std::min(min_y, unsigned(corner[1]));
    max_x = std::max(max_x, corner[0] + n - 1);
    max_y = std::max(max_y, corner[1] + n - 1);
  }
  if (footprints.empty()) return grid;

  const std::uint64_t width = std::uint64_t(max_x) - min_x + 1, height = std::uint64_t(max_y) - min_y + 1;
  if (width * height > max_cells) {
    std::ostringstream why;
    why << "the projected map would be " << width << " x " << height << " cells (" << width * res << " x "
        << height * res << " m), more than " << max_cells << ": not built";
    grid.problem = why.str();
    return grid;
  }
  // Leaves stacked in z over the same cells leave equal footprints; each is filled once, occupied
  // ones only (they win over free ones anyway), so the fill costs about the grid, not the leaves.
  std::sort(footprints.begin(), footprints.end(), [](const Footprint& a, const Footprint& b) {
    return std::tie(a.x0, a.y0, a.n, b.occupied) < std::tie(b.x0, b.y0, b.n, a.occupied);
  });
  footprints.erase(
      std::unique(footprints.begin(), footprints.end(),
                  [](const Footprint& a, const Footprint& b) { return a.x0 == b.x0 && a.y0 == b.y0 && a.n == b.n; }),
      footprints.end());
  grid.width = std::uint32_t(width);
  grid.height = std::uint32_t(height);
  grid.origin_x = tree_->keyToCoord(octomap::key_type(min_x)) - res / 2.0;
  grid.origin_y = tree_->keyToCoord(octomap::key_type(min_y)) - res / 2.0;
  grid.cells.assign(std::size_t(grid.width) * grid.height, ProjectedGrid::kUnknown);
  for (const Footprint& f : footprints) {
    const std::int8_t value = f.occupied ? ProjectedGrid::kOccupied : ProjectedGrid::kFree;
    for (unsigned y = f.y0 - min_y; y < f.y0 - min_y + f.n; ++y) {
      std::int8_t* row = grid.cells.data() + std::size_t(y) * grid.width;
      for (unsigned x = f.x0 - min_x; x < f.x0 - min_x + f.n; ++x)
        row[x] = std::max(row[x], value);  // unknown < free < occupied
    }
  }
  return grid;
}

namespace {
void checkDepth(unsigned depth, const char* who) {
  if (depth < 1 || depth > OccupancyMap::kMaxDepth)
    throw std::invalid_argument(std::string(who) + ": tree depth must be in 1..16, got " + std::to_string(depth));
}
}  // namespace

std::vector<OccupiedCells> OccupancyMap::occupiedCellsByDepth(unsigned max_depth) const {
  checkDepth(max_depth, "OccupancyMap::occupiedCellsByDepth");
  std::vector<OccupiedCells> by_depth(max_depth + 1);
  for (unsigned d = 0; d <= max_depth; ++d) {
    by_depth[d].depth = d;
    by_depth[d].size = tree_->getNodeSize(d);
  }
  // begin_leafs(max_depth) stops at max_depth and yields inner nodes there with their value, the
  // maximum of their children (kept current because insertion is not lazy).
  for (auto it = tree_->begin_leafs(max_depth), end = tree_->end_leafs(); it != end; ++it) {
    if (tree_->isNodeOccupied(*it)) by_depth[it.getDepth()].centres.emplace_back(it.getX(), it.getY(), it.getZ());
  }
  return by_depth;
}

OccupancyMap OccupancyMap::coarserCopy(unsigned tree_depth) const {
  checkDepth(tree_depth, "OccupancyMap::coarserCopy");
  OccupancyMap copy(params_);
  if (tree_->getRoot() == nullptr) return copy;
  // OctoMap has no public way to drop a node's children in place, so the cut tree is written in
  // the full (log-odds) stream format and read back into a fresh tree.
  std::stringstream stream;
  detail::writeFullCut(*tree_, tree_depth, stream);
  copy.tree_->readData(stream);
  copy.tree_->prune();  // cut siblings that ended up equal merge into one leaf
  return copy;
}

}  // namespace octomap_sink
