#include <octomap_sink/keyframe_clouds.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_set>

namespace octomap_sink {
namespace {
// Voxel indices are packed into 21 bits per axis; beyond +-2^20 a point is dropped (52 km at 0.05 m: no depth
// camera sees that far, and a finite 1e30 must not wrap onto a near voxel).
constexpr double kMaxVoxelIndex = double(1 << 20) - 1.0;
constexpr std::uint64_t kNoVoxel = ~std::uint64_t(0);

std::uint64_t packedIndex(double index) { return std::uint64_t(std::int64_t(index) + (1 << 20)) & 0x1fffff; }
}  // namespace

std::vector<float> voxelFilterCloud(const float* xyz, std::size_t count, std::size_t stride_floats, double voxel,
                                    std::size_t max_points) {
  if (!std::isfinite(voxel) || !(voxel > 0.0))
    throw std::invalid_argument("voxelFilterCloud: the voxel must be finite and positive");
  if (count > 0 && (xyz == nullptr || stride_floats < 3))
    throw std::invalid_argument("voxelFilterCloud: null cloud or stride below 3 floats");

  std::vector<float> kept;
  std::unordered_set<std::uint64_t> seen;
  const double inverse = 1.0 / voxel;
  // Neighbouring pixels mostly share a voxel (a Kinect pixel is ~3.5 mm at 2 m against 5 cm voxels): the
  // previous key answers most points without a hash look-up.
  std::uint64_t last_key = kNoVoxel;
  for (std::size_t i = 0; i < count; ++i) {
    const float* p = xyz + i * stride_floats;
    const float x = p[0], y = p[1], z = p[2];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !(z > 0.0f)) continue;
    // In double: x / voxel in float can round onto the next integer and put a point in its neighbour's voxel.
    const double ix = std::floor(double(x) * inverse), iy = std::floor(double(y) * inverse),
                 iz = std::floor(double(z) * inverse);
    if (std::abs(ix) > kMaxVoxelIndex || std::abs(iy) > kMaxVoxelIndex || std::abs(iz) > kMaxVoxelIndex) continue;
    const std::uint64_t key = packedIndex(ix) | packedIndex(iy) << 21 | packedIndex(iz) << 42;
    if (key == last_key) continue;
    last_key = key;
    if (!seen.insert(key).second) continue;
    kept.push_back(x);
    kept.push_back(y);
    kept.push_back(z);
  }

  const std::size_t n = kept.size() / 3;
  if (n > max_points) {
    // In place: index floor(i n / max_points) >= i, so no point is read after it has been overwritten. i n fits
    // in 64 bits: n points of 12 bytes are already in memory, so n < 2^32.
    for (std::size_t i = 0; i < max_points; ++i) {
      const std::size_t from = std::size_t(std::uint64_t(i) * n / max_points);
      for (int k = 0; k < 3; ++k) kept[3 * i + k] = kept[3 * from + k];
    }
    kept.resize(3 * max_points);
  }
  kept.shrink_to_fit();
  return kept;
}

void KeyframeClouds::add(std::int64_t id, double stamp, std::vector<float> xyz) {
  xyz.resize(xyz.size() / 3 * 3);  // whole points only
  xyz.shrink_to_fit();
  clouds_[id] = Cloud{stamp, std::make_shared<const std::vector<float>>(std::move(xyz))};
}

void KeyframeClouds::clear() { clouds_.clear(); }

std::size_t KeyframeClouds::bytes() const {
  std::size_t total = 0;
  for (const auto& entry : clouds_) total += entry.second.xyz->capacity() * sizeof(float);
  return total;
}

double KeyframeClouds::stampOf(std::int64_t id) const {
  const auto found = clouds_.find(id);
  return found == clouds_.end() ? std::numeric_limits<double>::quiet_NaN() : found->second.stamp;
}

bool KeyframeClouds::rebuild(OccupancyMap& out,
                             const std::function<bool(std::int64_t id, Eigen::Isometry3d& map_T_camera)>& pose_of,
                             const std::atomic<bool>* cancel, RebuildStats* stats) const {
  RebuildStats local;
  RebuildStats& counts = stats != nullptr ? *stats : local;
  counts = RebuildStats();
  out.reset();
  for (const auto& [id, cloud] : clouds_) {
    if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) return false;
    Eigen::Isometry3d map_T_camera = Eigen::Isometry3d::Identity();
    if (!pose_of(id, map_T_camera)) {
      ++counts.keyframes_without_pose;
      continue;
    }
    if (!out.checkSensorPose(map_T_camera).empty()) {
      ++counts.keyframes_bad_pose;
      continue;
    }
    const std::vector<float>& xyz = *cloud.xyz;
    counts.points_inserted += out.insertCloud(xyz.data(), xyz.size() / 3, 3, map_T_camera).points_inserted;
    ++counts.keyframes_inserted;
  }
  return true;
}

}  // namespace octomap_sink
