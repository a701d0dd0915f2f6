#pragma once

#include <string>

namespace octomap_sink {
/// Settings of the probabilistic occupancy map. Plain data; check with validate() before use.
struct MapParams {
  /// Edge of a leaf voxel [m]; 0.10 is the map accuracy the method asks for. Default 0.10.
  double resolution = 0.10;

  /// Rays longer than this are truncated [m]: space up to max_range is marked free and no hit is
  /// recorded, because Kinect v1 depth noise grows with distance (~40 mm at 5 m). <= 0 means no
  /// limit. Default 5.0.
  double max_range = 5.0;

  /// Points closer to the sensor origin than this are dropped [m] (Euclidean range): the Kinect v1
  /// does not measure reliably below ~0.5 m, so nearer returns are mostly noise. They carve no
  /// free space either. Default 0.3.
  double min_range = 0.3;

  /// Probability a voxel is occupied given a hit in it [-], in (0.5, 1). Default 0.7.
  double prob_hit = 0.7;

  /// Probability a voxel is occupied given a ray passed through it [-], in (0, 0.5). Default 0.4.
  double prob_miss = 0.4;

  /// Lower clamp of a voxel's occupancy probability [-]; clamping keeps the map able to change
  /// its mind and lets equal neighbours be pruned. Default 0.12.
  double clamping_thres_min = 0.12;

  /// Upper clamp of a voxel's occupancy probability [-]. Default 0.97.
  double clamping_thres_max = 0.97;

  /// Use OctoMap's discretised insertion: end points are snapped to voxel centres and duplicate
  /// end voxels cast one ray only. Faster, and at 0.10 m the loss of sub-voxel ray direction is
  /// invisible. Default true.
  bool discretize = true;

  /// Keep one point per map voxel before ray casting (the first point seen in the voxel, see
  /// OccupancyMap::insertCloud). Default true.
  bool downsample = true;

  /// Empty when the settings are usable, otherwise a sentence naming the first bad field.
  std::string validate() const;
};

}  // namespace octomap_sink
