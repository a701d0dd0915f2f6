#include "voxel_keys.h"

#include <algorithm>
#include <limits>

// On x86-64 an AVX2 copy is built beside the baseline SSE2 one and picked at load time; it
// halves the pass on CPUs that have AVX2. No FMA, so both copies give bit-identical keys.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define OCTOMAP_SINK_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define OCTOMAP_SINK_VECTOR_CLONES
#endif
// The body is a template inlined into each clone (clang does not clone templates).
#if defined(__GNUC__) || defined(__clang__)
#define OCTOMAP_SINK_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define OCTOMAP_SINK_ALWAYS_INLINE inline
#endif

namespace octomap_sink::detail {
namespace {
/// The pass over points `stride` floats apart. Branch-free so that it vectorises: bitwise &
/// instead of &&, selects instead of ifs, and floor() as a truncation corrected for negatives
/// (baseline x86-64 has no vector floor; the library call was the largest cost of the scalar
/// version). A compile-time stride lets GCC vectorise the interleaved loads too.
template <std::size_t kStride>
OCTOMAP_SINK_ALWAYS_INLINE void keysOf(const VoxelKeyPass& pass, const float* xyz, std::size_t stride, std::size_t n,
                                       std::uint64_t* keys, VoxelKeyPass::Rejected& rejected) {
  constexpr float kLimit = float(kKeyOffset);
  const std::size_t step = kStride != 0 ? kStride : stride;
  std::uint32_t kx[kVoxelBlock], ky[kVoxelBlock], kz[kVoxelBlock], bad[kVoxelBlock];
  const auto& a = pass.scale;
  const auto& b = pass.offset;
  std::int32_t invalid = 0, too_near = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const float x = xyz[j * step], y = xyz[j * step + 1], z = xyz[j * step + 2];
    const float range_sq = x * x + y * y + z * z;  // NaN or Inf when a coordinate is
    const float vx = a[0][0] * x + a[0][1] * y + a[0][2] * z + b[0];
    const float vy = a[1][0] * x + a[1][1] * y + a[1][2] * z + b[1];
    const float vz = a[2][0] * x + a[2][1] * y + a[2][2] * z + b[2];
    const std::int32_t measured = (range_sq <= std::numeric_limits<float>::max()) & (z != 0.0f);
    const std::int32_t near = measured & (range_sq < pass.min_range_sq);
    const std::int32_t good = measured & (range_sq >= pass.min_range_sq) & (vx >= -kLimit) & (vx < kLimit) &
                              (vy >= -kLimit) & (vy < kLimit) & (vz >= -kLimit) & (vz < kLimit);
    // A rejected point's value is replaced by 0 so that its conversion to int stays defined.
    const float cx = good ? vx : 0.0f, cy = good ? vy : 0.0f, cz = good ? vz : 0.0f;
    const std::int32_t tx = std::int32_t(cx), ty = std::int32_t(cy), tz = std::int32_t(cz);
    kx[j] = std::uint32_t(tx - std::int32_t(cx < float(tx)) + kKeyOffset);
    ky[j] = std::uint32_t(ty - std::int32_t(cy < float(ty)) + kKeyOffset);
    kz[j] = std::uint32_t(tz - std::int32_t(cz < float(tz)) + kKeyOffset);
    bad[j] = 1 - good;
    too_near += near;
    invalid += 1 - good - near;
  }
  rejected.invalid += std::size_t(invalid);
  rejected.too_near += std::size_t(too_near);
  // A rejected point's key becomes all ones (kNoKey): 0 - 1 wraps to it.
  for (std::size_t j = 0; j < n; ++j)
    keys[j] = std::uint64_t(kx[j]) | (std::uint64_t(ky[j]) << 16) | (std::uint64_t(kz[j]) << 32) |
              (std::uint64_t(0) - std::uint64_t(bad[j]));
}

OCTOMAP_SINK_VECTOR_CLONES void keysOfXyz(const VoxelKeyPass& pass, const float* xyz, std::size_t n,
                                          std::uint64_t* keys, VoxelKeyPass::Rejected& rejected) {
  keysOf<3>(pass, xyz, 3, n, keys, rejected);
}

OCTOMAP_SINK_VECTOR_CLONES void keysOfXyzPad(const VoxelKeyPass& pass, const float* xyz, std::size_t n,
                                             std::uint64_t* keys, VoxelKeyPass::Rejected& rejected) {
  keysOf<4>(pass, xyz, 4, n, keys, rejected);
}

OCTOMAP_SINK_VECTOR_CLONES void keysOfStrided(const VoxelKeyPass& pass, const float* xyz, std::size_t stride,
                                              std::size_t n, std::uint64_t* keys, VoxelKeyPass::Rejected& rejected) {
  keysOf<0>(pass, xyz, stride, n, keys, rejected);
}
}  // namespace

void VoxelKeyPass::run(const float* xyz, std::size_t stride, std::size_t n, std::uint64_t* keys,
                       Rejected& rejected) const {
  n = std::min(n, kVoxelBlock);
  if (stride == 3)
    keysOfXyz(*this, xyz, n, keys, rejected);
  else if (stride == 4)  // PCL's PointXYZ and the usual PointCloud2 layout
    keysOfXyzPad(*this, xyz, n, keys, rejected);
  else
    keysOfStrided(*this, xyz, stride, n, keys, rejected);
}

}  // namespace octomap_sink::detail
