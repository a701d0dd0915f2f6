#pragma once

// The per-point pass of OccupancyMap::insertCloud (internal, not installed). A Kinect frame has
// 307,200 points and this pass touches all of them, so it is written for the vectoriser; it is
// built with -fno-trapping-math, without which GCC will not vectorise float compares that may
// see NaN (the results are the same; only floating-point exception flags would differ), and on
// x86-64 also as an AVX2 clone chosen at load time.

#include <cstddef>
#include <cstdint>

namespace octomap_sink::detail {
constexpr int kKeyOffset = 32768;         ///< OctoMap key of the voxel at [0, res) (depth 16)
constexpr std::size_t kVoxelBlock = 256;  ///< points per call of VoxelKeyPass::run
/// Marks a point without a key; no packed key has the top 16 bits set.
constexpr std::uint64_t kNoKey = ~std::uint64_t(0);

/// Maps sensor-frame points to packed map voxel keys.
struct VoxelKeyPass {
  float scale[3][3];   ///< rotation sensor -> map divided by the resolution [1/m]
  float offset[3];     ///< sensor origin in the map divided by the resolution [-]
  float min_range_sq;  ///< points nearer than this get no key [m^2]

  /// Points without a key, by reason [-].
  struct Rejected {
    std::size_t invalid = 0;   ///< NaN/Inf coordinate, z == 0, or outside the tree
    std::size_t too_near = 0;  ///< nearer than min_range
  };

  /// keys[j] = kx | ky << 16 | kz << 32 of point j (OctoMap's floor(coordinate / res) + 32768),
  /// or kNoKey for a point with a NaN/Inf coordinate, z == 0, nearer than min_range, or outside
  /// the tree. Point j's x, y, z are xyz[j * stride + 0..2]; at most kVoxelBlock points are
  /// done. Adds the points without a key to `rejected`.
  void run(const float* xyz, std::size_t stride, std::size_t n, std::uint64_t* keys, Rejected& rejected) const;
};

}  // namespace octomap_sink::detail
