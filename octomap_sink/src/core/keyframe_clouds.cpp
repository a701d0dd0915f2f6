#include <octomap_sink/keyframe_clouds.h>

#include "voxel_keys.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_set>

namespace octomap_sink {

std::vector<float> voxelFilterCloud(const float* xyz, std::size_t count, std::size_t stride_floats, double voxel,
                                    std::size_t max_points) {
  if (!std::isfinite(voxel) || !(voxel > 0.0))
    throw std::invalid_argument("voxelFilterCloud: the voxel must be finite and positive");
  if (count > 0 && (xyz == nullptr || stride_floats < 3))
    throw std::invalid_argument("voxelFilterCloud: null cloud or stride below 3 floats");

  // The vectorised key pass of OccupancyMap::insertCloud (voxel_keys.h) with the camera frame as the "map" and the
  // voxel as its resolution: keys are floor(coordinate / voxel) + 32768 in float, kNoKey for a point with a
  // non-finite coordinate, z == 0, or more than 32767 voxels out on an axis. The map server filters every frame
  // (640 x 480 points) with it: median 1.3-1.6 ms of CPU per frame of the shipped TUM sample (best of 10 per frame),
  // against 3.8 ms for a scalar loop with the floor in double, timed interleaved on the same frames. An
  // open-addressing set instead of std::unordered_set measured the same and is not used.
  using detail::kNoKey;
  using detail::kVoxelBlock;
  detail::VoxelKeyPass pass{};
  const float inverse = float(1.0 / voxel);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pass.scale[r][c] = r == c ? inverse : 0.0f;
    pass.offset[r] = 0.0f;
  }
  pass.min_range_sq = 0.0f;
  constexpr std::uint64_t kFirstPositiveZ = std::uint64_t(detail::kKeyOffset);  // key of z in [0, voxel)

  std::vector<float> kept;
  std::unordered_set<std::uint64_t> seen;
  // Neighbouring pixels mostly share a voxel (a Kinect pixel is ~3.5 mm at 2 m against 5 cm voxels): the
  // previous key answers most points without a hash look-up.
  std::uint64_t last_key = kNoKey;
  std::uint64_t keys[kVoxelBlock];
  detail::VoxelKeyPass::Rejected rejected;
  for (std::size_t first = 0; first < count; first += kVoxelBlock) {
    const std::size_t n = std::min(kVoxelBlock, count - first);
    const float* block = xyz + first * stride_floats;
    pass.run(block, stride_floats, n, keys, rejected);
    for (std::size_t j = 0; j < n; ++j) {
      const std::uint64_t key = keys[j];
      if (key == last_key || key == kNoKey) continue;
      last_key = key;
      // All points of one voxel have z of one sign (z == 0 has no key): a voxel below z = 0 is behind the camera.
      if ((key >> 32) < kFirstPositiveZ) continue;
      if (!seen.insert(key).second) continue;
      const float* p = block + j * stride_floats;
      kept.insert(kept.end(), {p[0], p[1], p[2]});
    }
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

void KeyframeClouds::add(std::int64_t id, double stamp, std::shared_ptr<const std::vector<float>> xyz) {
  if (xyz == nullptr || xyz->size() % 3 != 0) {
    add(id, stamp, xyz == nullptr ? std::vector<float>() : *xyz);
    return;
  }
  clouds_[id] = Cloud{stamp, std::move(xyz)};
}

void KeyframeClouds::clear() { clouds_.clear(); }

std::vector<std::int64_t> KeyframeClouds::ids() const {
  std::vector<std::int64_t> ids;
  ids.reserve(clouds_.size());
  for (const auto& entry : clouds_) ids.push_back(entry.first);
  return ids;
}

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
